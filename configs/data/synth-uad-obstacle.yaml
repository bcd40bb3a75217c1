# Synthetic UAV-view obstacle scenes with all obstacles in one class, as paper 000 trains.
path: $UADLIB_DATA/synth-uad-obstacle
train: images/train
val: images/val
synth: {kind: uad, n_train: 200, n_val: 50, imgsz: 320, seed: 0, merge_classes: true}
names:
  0: obstacle
