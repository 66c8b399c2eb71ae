# Single-task ablation: only adp's loss counts; the other beliefs stay as dummy tasks (the
# release's ablations: the architecture is unchanged).
extends: base-6.yaml
aux:
  tasks: [adp]
