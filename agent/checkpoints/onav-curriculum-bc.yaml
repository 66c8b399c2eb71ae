# The curriculum checkpoint's first stage (agent/checkpoints/README.md): the starter's recipe
# (behaviour cloning from the A* oracle, teacher-forced, inflections weighted 3) on the easy
# curriculum: small single-storey houses, starts within 3 m of the goal, the goal often in view
# (onav-dataset split --out DIR --train-scenes 40 --val-scenes 4 --test-scenes 0
# --episodes-per-scene 50 --seed 100 --single-storey --max-rooms 3 --max-start-distance 3),
# warm-started from the starter's weights (onav-train run ... --warm-start
# agent/checkpoints/onav-starter.ckpt). Episodes of ~20 steps put STOP in ~1 label in 20, so the
# policy sees when to stop far more often than on the full split.
extends: onav-starter-bc.yaml
run:
  checkpoint_every: 5
eval:
  every_frames: 20000
  max_episodes: 20
