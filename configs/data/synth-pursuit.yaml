# Frames of the drone-pursuit world (uadlib.data.synth.pursuit_scene): one target quad-rotor seen by a
# follower camera at 1-12 m, half of the images whole frames (far targets a few pixels wide), half crops
# around the target (what a detector sees behind a search-area proposal). Generated on first use at
# `path` (the `synth:` mapping gives the generator's arguments; the same arguments always give the same
# files); `uad-synth pursuit DIR` writes the same set by hand.
# This is the set uadlib.data.synth.default_dataset("pursuit") keeps in $UADLIB_DATA/synth-pursuit
# ($UADLIB_DATA: ~/.cache/uadlib when the variable is unset).
path: $UADLIB_DATA/synth-pursuit
train: images/train
val: images/val
synth: {kind: pursuit, n_train: 400, n_val: 100, imgsz: 320, seed: 0, crop_fraction: 0.5}
names:
  0: drone
