# The paper's 6-action agent with every auxiliary task (spec/METHOD.md): every key the trainer
# reads is here; the other configurations extend this file and change what they name.
run:
  seed: 0
  frames: 125000000          # ~125 M frames an agent (the paper)
  checkpoint_every: 1000     # updates (the release); 4 envs x 128 steps: ~0.5 M frames
  split: ""                  # a directory written by onav-dataset split; or --split DIR
  semantics: ground_truth    # or predicted: the frozen segmenter below on each training frame
  segmenter: ""              # predicted only: a segmenter checkpoint (onav-train segmenter)
  warm_start: ""             # a checkpoint to start from (fine-tuning)
  threads: 2
  max_episode_steps: 500
policy:
  num_actions: 6
  tethered: false
  auxiliary_beliefs: true
  beliefs: [cpca_short, cpca_long, pbl, gid, adp, coverage]
  sge: true
  goal_mask: false           # beyond the paper: a 9th visual channel, where the goal category's pixels are
  belief_size: 196
  single_belief_size: 512
  height: 240
  width: 320
  dropout: 0.1
  depth_scale: 0.1           # the release: depth / 10 after the challenge's normalisation
reward:
  shaped: true
  slack: -1.0e-4
  exploration: true
  exploration_scale: 0.25
  exploration_decay: 0.995
  success: 2.5
  distance: 0                # beyond the paper: habitat's ObjectNav reward, this x the decrease of distance_to_goal (m)
  voxel_size: 2.5
  cell_size: 0.5
  voxel_rounding: floor      # the release truncates toward zero
aux:
  tasks: [cpca_short, cpca_long, pbl, gid, adp, coverage]
  cpca_short: {k: 4, beta: 0.05, p: 0.2}
  cpca_long: {k: 32, beta: 0.05, p: 0.2}   # the paper: 16; the release: 32
  pbl: {k: 8, beta: 0.15, p: 0.2}
  gid: {k: 4, beta: 0.1, p: 0.2}
  adp: {k: 6, beta: 0.25, p: 0.2}
  coverage: {k: 16, beta: 0.025, p: 0.4}
  dropout: 0.1
  pbl_phi_norm: 0.002
  pbl_prediction_norm: 0.02
ppo:
  envs: 4
  rollout: 128
  epochs: 4
  minibatches: 2
  lr: 2.5e-4
  adam_eps: 1.0e-5
  clip: 0.2
  value_clip: 0.2
  value_coef: 0.5
  entropy_coef: -1           # < 0: 0.01 with 4 actions, 0.0075 with 6
  attention_entropy_coef: 0.075
  gamma: 0.99
  lambda: 0.95
  max_grad_norm: 0.5
  critic_warmup_frames: 0    # after a warm start (bc-then-ppo.yaml): the critic alone learns
  actor_ramp_frames: 0       # then every other parameter's learning rate ramps to lr
tether:
  switch_frames: 100000000   # the behaviour head becomes the tethered one (the release: 1e8)
bc:                          # behaviour cloning from the A* oracle instead of PPO (bc-oracle.yaml)
  enabled: false
  teacher_forcing: 1.0       # chance the oracle's action is executed (below 1: DAgger); it labels every step
  inflection_weight: 1.0     # weight of a step whose label differs from the previous one
  look_around: 0             # N > 0: the first N labels turn left until a goal pixel is in view, then the oracle's
  demos: ""                  # a file of onav-train demos to replay instead of the live oracle
  stop_threshold: 0          # > 0: the policy's own actions follow eval.stop_threshold's rule (DAgger)
eval:                        # the paper's protocol: val in gt mode, sampled actions, best.ckpt by SPL
  every_frames: 4000000      # frames between evaluations on SPLIT/objectnav/val (at each multiple); 0: never
  max_episodes: -1           # the first N val episodes (all when < 0)
  max_steps: 500             # the challenge's step limit
  head: auto                 # auto (the tethered head when there is one), act or tether
  greedy: false              # true: the argmax action instead of a sampled one
  episodes: val              # val, or train (SPLIT/objectnav/train: no best.ckpt)
  stop_threshold: 0          # > 0: STOP whenever its probability is at least this, else never
