# No auxiliary tasks: one GRU of 512 feeding the heads (its output dropout kept).
extends: base-6.yaml
policy:
  auxiliary_beliefs: false
aux:
  tasks: []
