# The starter checkpoint's second stage (agent/checkpoints/README.md): DAgger from the
# teacher-forced clone (onav-train run ... --warm-start its checkpoint). Half the steps execute
# the policy's own sampled action and the oracle labels every step, so the policy learns to
# recover from its mistakes and not to stop where the oracle would not: teacher forcing alone
# never shows it the states its own sampling leads to. Inflections are not weighted here (the
# weight of 3 of the first stage made STOP, 1 label in ~40, the policy's choice too often when
# sampled).
extends: onav-starter-bc.yaml
bc:
  teacher_forcing: 0.5
  inflection_weight: 1.0
