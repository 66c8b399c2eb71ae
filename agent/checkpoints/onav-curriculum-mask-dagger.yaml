# The goal-mask DAgger run (onav-curriculum-mask.yaml), continued with the policy acting on
# three steps in four instead of one in two (onav-train run ... --warm-start its checkpoint).
# At teacher forcing 0.5 its training episodes succeeded 0.7-0.8 of the time while the policy
# alone succeeded 0.14 on train episodes and 0.15 on val (all 170; README): not overfitting,
# but the oracle's half of the steps keeps the policy off the states it reaches alone, where it
# stops too early. DAgger converges on the policy's own state distribution as the oracle's
# share goes to 0.
extends: onav-curriculum-mask.yaml
bc:
  teacher_forcing: 0.25
