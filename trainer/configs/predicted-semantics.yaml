# Fine-tuning on predicted semantics (the paper's "+RedNet fine-tune"): a frozen RedNet on each
# training frame gives the semantic input and SGE. Not implemented yet: the trainer refuses it.
extends: tether-6.yaml
run:
  frames: 135000000
  semantics: predicted
  warm_start: ""
