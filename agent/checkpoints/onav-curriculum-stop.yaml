# The DAgger stage at teacher forcing 0.1 (onav-curriculum-look-dagger.yaml, onav-curriculum.ckpt),
# continued with the policy acting on every step (teacher forcing 0: the oracle only labels) and
# acting as it is played: bc.stop_threshold 0.5, the rule that took onav-curriculum.ckpt from
# 0.471 success sampled to 0.635 on all 170 val episodes (README). Sampled, a STOP of small
# probability ends a training episode before its later states are labelled; under the rule the
# training episodes reach the states the deployed policy reaches, where 30 of its 170 val
# episodes ran to 500 steps (plateaus and loops) and 18 stopped with confidence too early.
# The in-run evaluations play by the same rule.
# Result (README, ninth session): worse. Every checkpoint of 150 k frames scored 0.25-0.52 success
# on all 170 val episodes against the 0.635 it started from, swinging between checkpoints.
extends: onav-curriculum-look-dagger.yaml
bc:
  teacher_forcing: 0
  stop_threshold: 0.5
eval:
  stop_threshold: 0.5
