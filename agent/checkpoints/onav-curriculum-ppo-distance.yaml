# onav-curriculum-ppo.yaml (the paper's PPO on the easy curriculum, from the starter) with one
# change: habitat's ObjectNav reward measure added to the acting head's reward, 1.0 x the
# decrease of distance_to_goal each step (habitat-lab's NavRLEnv: slack + the measure's
# decrease + success). The paper's sparse success gave PPO about one success in ten episodes
# to learn from; this pays every step that nears the goal and charges every step away, and an
# early STOP far from the goal forgoes the rest. The tethered head keeps the success reward.
extends: onav-curriculum-ppo.yaml
reward:
  distance: 1.0
eval:
  every_frames: 24576        # the same first 40 val episodes, gt mode, sampled
