# onav-agent.ckpt, stage 1: the curriculum agent's recipe (DAgger from the oracle at teacher
# forcing 0.1, one epoch a batch, lr 1e-4, goal mask, look-around teacher) on houses of every
# size (5-9 rooms, the generator's whole range) and starts up to 6 m from the goal, single
# storey; warm-started from onav-curriculum-epoch1.ckpt (houses of at most 3 rooms, starts
# within 3 m). Run from the repository root on a split made by
#   onav-dataset split --out STAGE1 --train-scenes 60 --val-scenes 4 --test-scenes 0 \
#     --episodes-per-scene 40 --seed 200 --single-storey --max-start-distance 6
# The in-run evaluation plays all of STAGE1's val episodes (160) at the curriculum agent's
# threshold; stages are compared on the whole-distribution val split, not on these.
extends: ../../agent/checkpoints/onav-curriculum-epoch1.yaml
run:
  frames: 8000000
  warm_start: agent/checkpoints/onav-curriculum-epoch1.ckpt
eval:
  every_frames: 98304
  max_episodes: -1
  stop_threshold: 0.9
