# The starter checkpoint's first stage (agent/checkpoints/README.md): behaviour cloning from
# the A* oracle, teacher-forced, on the procedural train split (onav-dataset split --out DIR
# --train-scenes 40 --val-scenes 4 --test-scenes 0 --episodes-per-scene 50 --seed 0).
# Sized for a 2-core CPU: the network's input at half the paper's resolution (120x160: the
# same architecture, a quarter of the CNN's work; onav-agent resizes the challenge's frames to
# it), and many small gradient steps per rollout (minibatches of one environment's 128 steps,
# 4 epochs), because on this machine the gradient steps, not the frames, are what is scarce.
extends: ../../trainer/configs/bc-oracle.yaml
run:
  frames: 400000
  checkpoint_every: 10       # updates of 1,024 frames
policy:
  height: 120
  width: 160
ppo:
  envs: 8
  minibatches: 8
  epochs: 4
  lr: 5.0e-4
bc:
  inflection_weight: 3.0     # STOP and turns, rare among the labels, weigh more (PIRLNav)
eval:
  every_frames: 40000
  max_episodes: 20
