# Fine-tuning on predicted semantics (the paper's "+RedNet fine-tune", spec/METHOD.md): from a
# trained tether-6 checkpoint, the frozen segmenter runs on each training frame (resized to
# its input, the prediction resized back by nearest) and gives the semantic input and SGE;
# PPO continues for 10 M frames. Name the checkpoint and the segmenter in a file that extends
# this one (run.warm_start, run.segmenter).
extends: tether-6.yaml
run:
  frames: 135000000          # 10 M frames past the base's ~125 M
  semantics: predicted
  segmenter: ""              # required: an onav-train segmenter checkpoint
  warm_start: ""             # the trained checkpoint to fine-tune
