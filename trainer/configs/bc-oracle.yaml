# Behaviour cloning from onav's A* oracle (beyond the paper: PIRLNav, CVPR 2023, imitation
# first): the default tethered 6-action agent, every head trained by cross-entropy on the
# oracle's action at every step, the auxiliary losses on. One pass over each rollout.
# teacher_forcing 1 is teacher-forced cloning; below 1 the policy's own action is executed
# that often and the oracle still labels the step (DAgger), which teaches recovery.
extends: tether-6.yaml
run:
  frames: 2000000
  checkpoint_every: 100
ppo:
  epochs: 1
  lr: 2.5e-4
bc:
  enabled: true
  teacher_forcing: 1.0
  inflection_weight: 1.0     # PIRLNav weights inflections by ~3; 1 keeps the plain loss
