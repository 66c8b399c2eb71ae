# onav-curriculum-slow.yaml continued with `--resume` from its last checkpoint (986,112 frames,
# the weights of onav-curriculum-slow.ckpt) on the wider curriculum (`--curriculum` a split of
# 120 train houses whose first 40 are the curriculum's, the same 4 val houses), its in-run
# evaluations of all 170 val episodes under the stop threshold chosen for those weights on 170
# train episodes (0.95) instead of 0.5: only run.split and eval.* differ, which is what --resume
# allows to change.
# Result (README, eleventh session): 0.794 / 0.485 at 1,081,344 frames, 0.724 / 0.467 at
# 1,179,648, significantly below onav-curriculum-epoch1.yaml on success at the same frames; stopped.
extends: onav-curriculum-slow.yaml
eval:
  stop_threshold: 0.95
