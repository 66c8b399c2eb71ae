# Single-task ablation: only cpca_short's loss counts; the other beliefs stay as dummy tasks (the
# release's ablations: the architecture is unchanged).
extends: base-6.yaml
aux:
  tasks: [cpca_short]
