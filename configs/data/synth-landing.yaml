# Synthetic top-down landing scenes (uadlib.data.synth.landing_scene), oriented boxes like the
# private landing set of paper 004. Generated on first use at `path`; `uad-synth landing DIR`
# writes the same set by hand. This is the set uadlib.data.synth.default_dataset("landing") keeps.
path: $UADLIB_DATA/synth-landing
task: obb
train: images/train
val: images/val
synth: {kind: landing, n_train: 200, n_val: 50, imgsz: 320, seed: 0}
names:
  0: vehicle
  1: mark
