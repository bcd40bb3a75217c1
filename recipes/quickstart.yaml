# The README's first command: UAD-YOLOv8 fine-tuned briefly on the avoidance simulator's obstacle images
# (configs/data/synth-flight.yaml, generated on first use), starting from the shipped checkpoint
# weights/uad-yolov8-flight.pt (trained from scratch by recipes/uad-yolov8-flight.yaml; its log and
# metrics are in weights/), validated after every epoch. A few minutes on two CPU cores.
model: uad-yolov8-v4.yaml
weights: uad-yolov8-flight.pt
data: synth-flight.yaml
imgsz: 320
epochs: 2
batch: 8
nbs: 8 # one optimizer step per batch: 50 steps an epoch
optimizer: AdamW
lr0: 0.0002 # a tenth of the pretraining rate: fine-tuning, not training again
momentum: 0.9
warmup_epochs: 0.0
close_mosaic: 2 # no mosaic: the flight camera sees whole frames
cache_images: true
workers: 2
name: quickstart
exist_ok: true # rerunning reuses runs/train/quickstart (the README's uad-val path); the old results.csv
# is kept as results.prev-N.csv, and a second run while one is going is refused (one owner per folder)
