# The 4-action agent (no LOOK_UP / LOOK_DOWN).
extends: base-6.yaml
policy:
  num_actions: 4
