# onav-curriculum-slow.yaml (teacher forcing 0.1, lr 1e-4) with the policy's own actions in the
# rollouts taken by the rule it is evaluated and played by (bc.stop_threshold 0.5: STOP iff
# p(STOP) >= 0.5, else a sample of the others). The ninth session tried the rule only at teacher
# forcing 0 and lr 5e-4, and the tenth session's teacher forcing 0 at lr 1e-4 without the rule
# fell as well (onav-curriculum-slow-own.yaml, README), so the rule itself was not yet measured.
# From the same control checkpoint (743,424 frames) as onav-curriculum-slow.yaml, beside it.
# Result (README, tenth session): 0.406 / 0.285 at 786,432 frames, significantly below
# onav-curriculum-slow.yaml at the same frames (more early STOPs); stopped there.
extends: onav-curriculum-slow.yaml
bc:
  stop_threshold: 0.5
