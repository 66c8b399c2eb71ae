# onav-curriculum-slow.yaml (lr 1e-4) with the policy acting on every step (bc.teacher_forcing 0:
# the oracle only labels), sampled as the paper's policy acts (no bc.stop_threshold). The ninth
# session's teacher-forcing-0 stage ran at lr 5e-4 and under the stop rule at once, and fell from
# 0.635 to 0.25-0.52 (README); this run separates the learning rate from the rule. It starts from
# the same control checkpoint (743,424 frames) as onav-curriculum-slow.yaml and runs beside it.
# Result (README, tenth session): 0.441 / 0.315 at 786,432 frames, significantly below
# onav-curriculum-slow.yaml at the same frames (more early STOPs); stopped there.
extends: onav-curriculum-slow.yaml
bc:
  teacher_forcing: 0
