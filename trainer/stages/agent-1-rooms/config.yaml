run:
  seed: 0
  frames: 8000000
  checkpoint_every: 5
  split: /work/data/stage-rooms
  semantics: ground_truth
  segmenter: ""
  warm_start: agent/checkpoints/onav-curriculum-epoch1.ckpt
  threads: 1
  max_episode_steps: 500
policy:
  num_actions: 6
  tethered: true
  auxiliary_beliefs: true
  beliefs: [cpca_short, cpca_long, pbl, gid, adp, coverage]
  sge: true
  goal_mask: true
  belief_size: 196
  single_belief_size: 512
  height: 120
  width: 160
  dropout: 0.10000000000000001
  depth_scale: 0.10000000000000001
reward:
  shaped: true
  slack: -0.0001
  exploration: true
  exploration_scale: 0.25
  exploration_decay: 0.995
  success: 2.5
  distance: 0
  voxel_size: 2.5
  cell_size: 0.5
  voxel_rounding: floor
aux:
  tasks: [cpca_short, cpca_long, pbl, gid, adp, coverage]
  cpca_short:
    k: 4
    beta: 0.050000000000000003
    p: 0.20000000000000001
  cpca_long:
    k: 32
    beta: 0.050000000000000003
    p: 0.20000000000000001
  pbl:
    k: 8
    beta: 0.14999999999999999
    p: 0.20000000000000001
  gid:
    k: 4
    beta: 0.10000000000000001
    p: 0.20000000000000001
  adp:
    k: 6
    beta: 0.25
    p: 0.20000000000000001
  coverage:
    k: 16
    beta: 0.025000000000000001
    p: 0.40000000000000002
  dropout: 0.10000000000000001
  pbl_phi_norm: 0.002
  pbl_prediction_norm: 0.02
ppo:
  envs: 8
  rollout: 128
  epochs: 1
  minibatches: 8
  lr: 0.0001
  adam_eps: 1.0000000000000001e-05
  clip: 0.20000000000000001
  value_clip: 0.20000000000000001
  value_coef: 0.5
  entropy_coef: -1
  attention_entropy_coef: 0.074999999999999997
  gamma: 0.98999999999999999
  lambda: 0.94999999999999996
  max_grad_norm: 0.5
  critic_warmup_frames: 0
  actor_ramp_frames: 0
tether:
  switch_frames: 100000000
bc:
  enabled: true
  teacher_forcing: 0.10000000000000001
  look_around: 12
  stop_threshold: 0
  inflection_weight: 1
  demos: ""
eval:
  every_frames: 98304
  max_episodes: -1
  max_steps: 500
  greedy: false
  stop_threshold: 0.90000000000000002
  episodes: val
  head: act
