# The default: the 6-action agent with a tethered head trained on the success reward alone,
# acting from tether.switch_frames on.
extends: base-6.yaml
policy:
  tethered: true
