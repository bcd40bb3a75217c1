# The README's first command: UAD-YOLOv8 trained briefly on the embedded synthetic UAV obstacle set
# (generated on first use), validated after every epoch. A few minutes on two CPU cores; for a
# real run use recipes/uad-yolov8-synth.yaml (300 epochs) or recipes/uad-yolov8-uad.yaml.
model: uad-yolov8-v4.yaml
data: synth-uad.yaml
single_cls: true
imgsz: 320
epochs: 3
batch: 8
nbs: 8 # one optimizer step per batch: 25 steps an epoch instead of 3
workers: 2
warmup_epochs: 1.0
close_mosaic: 1
name: quickstart
exist_ok: true # rerunning reuses runs/train/quickstart (the README's uad-val path); the old results.csv
# is kept as results.prev-N.csv, and a second run while one is going is refused (one owner per folder)
