# Without the SGE feature in the step embedding.
extends: base-6.yaml
policy:
  sge: false
