# Fine-tuning the starter on predicted semantics (agent/checkpoints/README.md; the paper's
# "+RedNet fine-tune", spec/METHOD.md): PPO from onav-starter.ckpt with the frozen
# onav-segmenter.ckpt on every training frame. Paths are relative to the repository root (run
# it from there). Sized for a 2-core CPU as the starter was (120x160, 8 environments,
# minibatches of one environment, 4 epochs); the starter was cloned, so it has no trained
# critic: the critic learns alone first, then the actor's learning rate ramps up (PIRLNav's
# schedule, bc-then-ppo.yaml). The paper fine-tunes past its tether switch (1e8 of 125 M
# frames), so the tethered head, the one onav-agent plays, acts here from the start.
extends: ../../trainer/configs/predicted-semantics.yaml
run:
  frames: 115776             # the starter's 75,776 + 40,000
  checkpoint_every: 5        # updates of 1,024 frames
  segmenter: agent/checkpoints/onav-segmenter.ckpt
  warm_start: agent/checkpoints/onav-starter.ckpt
policy:
  height: 120
  width: 160
ppo:
  envs: 8
  minibatches: 8
  epochs: 4
  critic_warmup_frames: 8192
  actor_ramp_frames: 8192
tether:
  switch_frames: 0
eval:
  every_frames: 0            # scored afterwards on the 200 val episodes in challenge mode
