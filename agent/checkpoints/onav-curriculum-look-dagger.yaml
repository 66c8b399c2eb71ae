# The look-around stage (onav-curriculum-look.yaml), continued with the policy acting on nine
# steps in ten instead of three in four (onav-train run ... --warm-start its checkpoint). At
# teacher forcing 0.25 its training episodes succeeded 0.60 of the time while the policy alone
# succeeded 0.29 on val (all 170; README): the oracle's share still keeps it off the states it
# reaches alone. DAgger converges on the policy's own state distribution as that share goes to 0.
extends: onav-curriculum-look.yaml
bc:
  teacher_forcing: 0.1
