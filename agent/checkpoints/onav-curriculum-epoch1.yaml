# onav-curriculum-slow.yaml with one epoch over each update's 1,024 frames instead of four
# (ppo.epochs 1), warm-started from onav-curriculum-slow.ckpt (its last weights, 986,112 frames,
# with the auxiliary heads) on the wider curriculum (120 train houses, the same 4 val houses).
# Why: at four epochs the update took 22.5 s of each 25.3 s (metrics.jsonl's time_learn_s), the
# fresh frames 2.8 s, and the policy fits each batch it has just collected (the online fitting:
# a stage's own training episodes rose as its val episodes fell, README, ninth and tenth
# sessions). One epoch takes a quarter of the learning time per frame, so it takes more gradient
# steps per second, each on frames not seen before.
extends: onav-curriculum-slow.yaml
ppo:
  epochs: 1
eval:
  stop_threshold: 0.95
