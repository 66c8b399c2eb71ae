# Sparse-reward fine-tuning: one head, 2.5 * success only, from a trained base-6 checkpoint
# (its weights, optimiser state and frame count). Name the checkpoint in run.warm_start.
extends: base-6.yaml
run:
  frames: 135000000          # 10 M frames past the base's ~125 M
  warm_start: ""             # required: the base checkpoint
reward:
  shaped: false
