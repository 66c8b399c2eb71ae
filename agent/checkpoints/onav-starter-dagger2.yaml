# The starter checkpoint's third stage (agent/checkpoints/README.md): more DAgger from the
# second stage's weights, the policy acting on three steps in four (the oracle on one), so that
# it spends more of its training in the states its own actions reach, near goals in particular,
# where the oracle's label is STOP: the second stage left it heading for goals without stopping.
extends: onav-starter-dagger.yaml
bc:
  teacher_forcing: 0.25
