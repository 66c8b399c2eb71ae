# onav-curriculum-slow.yaml with one epoch over each update's 1,024 frames instead of four
# (ppo.epochs 1), warm-started from onav-curriculum-slow.ckpt (its last weights, 986,112 frames,
# with the auxiliary heads) on the wider curriculum (120 train houses, the same 4 val houses).
# Why: at four epochs the update took 22.5 s of each 25.3 s (metrics.jsonl's time_learn_s), the
# fresh frames 2.8 s, and the policy fits each batch it has just collected (the online fitting:
# a stage's own training episodes rose as its val episodes fell, README, ninth and tenth
# sessions). One epoch takes a quarter of the learning time per frame: 2.6 times the frames in
# the same wall time (measured beside onav-curriculum-slow-95.yaml), each gradient step on frames
# not fitted before.
# Result (README, eleventh session): 0.806 / 0.841 / 0.888 / 0.829 / 0.841 success at 1,081,344
# to 1,474,560 frames (stop threshold 0.95), significantly above onav-curriculum-slow-95.yaml on
# success at 1,179,648; its last evaluated weights ship as onav-curriculum-epoch1.ckpt (0.865 at
# 0.9).
extends: onav-curriculum-slow.yaml
ppo:
  epochs: 1
eval:
  stop_threshold: 0.95
