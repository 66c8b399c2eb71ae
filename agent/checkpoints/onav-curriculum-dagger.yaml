# The curriculum checkpoint's second stage (agent/checkpoints/README.md): DAgger on the easy
# curriculum from the first stage (onav-train run ... --warm-start its checkpoint): the policy
# acts on half the steps, the oracle labels every step, inflections unweighted. Teacher forcing
# alone left the policy stopping after about as many steps as the oracle takes, wherever it was:
# on its own trajectories it learns where to stop.
extends: onav-curriculum-bc.yaml
bc:
  teacher_forcing: 0.5
  inflection_weight: 1.0
