# Small obstacles: the UAV-view scenes with every obstacle standing far from the camera, so that most are
# under 32 px (sqrt of the box area) at 256 px, as on UAD (paper 000, Section 4.1). One class, as paper 000
# trains. Sized for ablations to a plateau on a CPU (docs/data.md has its statistics).
path: $UADLIB_DATA/synth-uad-small
train: images/train
val: images/val
synth: {kind: uad, n_train: 240, n_val: 80, imgsz: 256, seed: 0, merge_classes: true, far_bias: 1.2, nearest: 0.25, max_objects: 36, min_objects: 10}
names:
  0: obstacle
