# RL after behaviour cloning (PIRLNav's schedule): PPO from a bc-oracle.yaml checkpoint, the
# critic alone learning first (its head starts untrained), then the actor's learning rate
# ramping up. Name the behaviour-cloned checkpoint in run.warm_start.
extends: tether-6.yaml
run:
  warm_start: ""             # required: a checkpoint of bc-oracle.yaml
ppo:
  critic_warmup_frames: 50000
  actor_ramp_frames: 100000
