# onav-curriculum-look-dagger-170.yaml at a fifth of the learning rate (ppo.lr 1e-4 for 5e-4),
# warm-started from the same control checkpoint (743,424 frames) that that configuration resumes,
# run beside it on the same machine: the two are paired, frame for frame. At 5e-4 and 4 epochs of
# 8 minibatches on each 1,024 fresh frames, success of all 170 val episodes swung by 0.2 between
# checkpoints 9-45 k frames apart (README, ninth session); a smaller step should swing less.
# Result (README, tenth session): 0.612 / 0.419 at 786,432 frames, 0.494 at 884,736, 0.565 at
# 983,040: level with its start, significantly above the three other stages at 786,432.
extends: onav-curriculum-look-dagger-170.yaml
ppo:
  lr: 0.0001
