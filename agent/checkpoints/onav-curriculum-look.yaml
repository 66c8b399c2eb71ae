# The goal-mask DAgger stage (onav-curriculum-mask-dagger.yaml: the policy acts on three steps
# in four), continued with the teacher looking around first (onav-train run ... --warm-start
# its checkpoint): bc.look_around 12 labels an episode's first steps TURN_LEFT, a full turn at
# most, until a goal pixel has been in view, then the A* oracle's. The oracle alone heads
# straight for a goal it has never seen, which no policy can imitate from its frames: the
# goal-mask policy's quits were mostly episodes that never had a goal pixel in view (README).
# Turning in place adds no path length, so it costs SPL nothing.
extends: onav-curriculum-mask-dagger.yaml
bc:
  look_around: 12
