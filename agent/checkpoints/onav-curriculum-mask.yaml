# DAgger on the easy curriculum (onav-curriculum-dagger.yaml: the policy acts on half the steps,
# the oracle labels every step) with one change to the network: policy.goal_mask, a 9th visual
# channel that marks the goal category's pixels (beyond the paper). Warm-started from the
# starter (onav-train run ... --warm-start agent/checkpoints/onav-starter.ckpt), whose stem gets
# the new channel at zero weight: the same policy at first. The paper's network sees the goal
# only as an id beside 42 embedded classes, and must learn which class each id names before it
# can turn towards what it sees; the starter's 75 k frames had not taught it that (its final
# distance to the goal was no better than its first), and neither did 100 k more of cloning or
# 57-75 k of PPO on this curriculum (README).
extends: onav-curriculum-dagger.yaml
policy:
  goal_mask: true
eval:
  every_frames: 24576        # the first 40 val episodes, gt mode, sampled, the acting head: the
  max_episodes: 40           # same evaluation as the PPO runs' and the starter's 0.025
  head: act
