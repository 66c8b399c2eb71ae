# onav-curriculum-look-dagger.yaml (teacher forcing 0.1, sampled, lr 5e-4), continued from the
# ninth session's control (the same stage warm-started from onav-curriculum.ckpt, 743,424 frames)
# with `--resume`, measured as onav-curriculum.ckpt was: every 98,304 frames an evaluation of all
# 170 val episodes under the stop rule (eval.stop_threshold 0.5), one libtorch thread, so that
# each is paired with onav-train eval's 0.635 for the shipped weights. Only run.threads and eval.*
# differ from the stage's configuration, which is what --resume allows to change.
# Result (README, tenth session): 0.376 / 0.256 at 786,432 frames, significantly below its start
# (0.565 / 0.372) and below onav-curriculum-slow.yaml at the same frames; stopped there.
extends: onav-curriculum-look-dagger.yaml
run:
  threads: 1
eval:
  every_frames: 98304
  max_episodes: -1
  stop_threshold: 0.5
