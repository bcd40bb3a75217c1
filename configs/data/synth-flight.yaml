# Left views of the avoidance simulator's 3-D stereo obstacle world (uadlib.data.synth.flight_scene):
# the four UAD classes, rendered by the same ray caster as the closed-loop flight's camera frames.
# Generated on first use at `path` (the `synth:` mapping gives the generator's arguments; the same
# arguments always give the same files); `uad-synth flight DIR` writes the same set by hand.
# This is the set uadlib.data.synth.default_dataset("flight") keeps in $UADLIB_DATA/synth-flight
# ($UADLIB_DATA: ~/.cache/uadlib when the variable is unset).
path: $UADLIB_DATA/synth-flight
train: images/train
val: images/val
synth: {kind: flight, n_train: 400, n_val: 100, imgsz: 320, seed: 0, merge_classes: false}
names:
  0: pole
  1: tree
  2: car
  3: person
