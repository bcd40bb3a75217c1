# Synthetic UAV-view obstacle scenes (uadlib.data.synth.uad_scene): four classes like UAD.
# Generated on first use at `path` (the `synth:` mapping gives the generator's arguments; the same
# arguments always give the same files); `uad-synth uad DIR` writes the same set by hand.
# This is the set uadlib.data.synth.default_dataset("uad") keeps in $UADLIB_DATA/synth-uad
# ($UADLIB_DATA: ~/.cache/uadlib when the variable is unset).
path: $UADLIB_DATA/synth-uad
train: images/train
val: images/val
synth: {kind: uad, n_train: 200, n_val: 50, imgsz: 320, seed: 0, merge_classes: false}
names:
  0: pole
  1: tree
  2: car
  3: person
