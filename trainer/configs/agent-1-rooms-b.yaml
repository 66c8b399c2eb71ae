# onav-agent.ckpt, stage 1 continued where no run directory of agent-1-rooms.yaml is left to
# --resume: warm-started from its measured export (trainer/stages/agent-1-rooms/ckpt.96.ckpt,
# 1,572,864 frames, with its auxiliary modules; Adam starts afresh), on the same STAGE1 split.
extends: agent-1-rooms.yaml
run:
  warm_start: trainer/stages/agent-1-rooms/ckpt.96.ckpt
