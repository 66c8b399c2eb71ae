# The paper's PPO on the easy curriculum (onav-dataset split --out DIR --train-scenes 40
# --val-scenes 4 --test-scenes 0 --episodes-per-scene 50 --seed 100 --single-storey
# --max-rooms 3 --max-start-distance 3), from the starter (onav-train run ... --warm-start
# agent/checkpoints/onav-starter.ckpt): bc-then-ppo.yaml's schedule after behaviour cloning
# (the critic alone first, then the actor's learning rate ramping up), shortened to this
# machine's frames. The behaviour head acts, on the paper's shaped reward (slack, exploration,
# success 2.5), and the evaluation plays it: with the tethered head acting
# on the success reward alone, 30 k frames only raised its entropy (0.74 to 1.17) and lowered
# its success (README).
extends: ../../trainer/configs/bc-then-ppo.yaml
run:
  frames: 400000
  checkpoint_every: 4        # updates of 1,024 frames
policy:
  height: 120                # the starter's input
  width: 160
ppo:
  envs: 8
  minibatches: 8
  epochs: 4
  lr: 1.0e-4                 # below the cloning's 5e-4: a warm-started network
  critic_warmup_frames: 8192
  actor_ramp_frames: 16384
eval:
  every_frames: 32768        # each costs ~5 min on this machine (40 episodes, many to 500 steps)
  max_episodes: 40
  head: act
