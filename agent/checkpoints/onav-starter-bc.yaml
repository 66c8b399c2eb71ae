# The starter checkpoint's first stage (agent/checkpoints/README.md): behaviour cloning from
# the A* oracle, teacher-forced, on the procedural train split (onav-dataset split --out DIR
# --train-scenes 40 --val-scenes 4 --test-scenes 0 --episodes-per-scene 50 --seed 0).
extends: ../../trainer/configs/bc-oracle.yaml
run:
  frames: 400000
  checkpoint_every: 20       # updates of 1,024 frames
ppo:
  envs: 8
  minibatches: 4             # 2 environments x 128 steps a minibatch
  epochs: 2
  lr: 5.0e-4
eval:
  every_frames: 40000
  max_episodes: 20
