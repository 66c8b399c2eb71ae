# Without the exploration reward (slack and success only).
extends: base-6.yaml
reward:
  exploration: false
