# The pretrained UAD-YOLOv8 that ships as weights/uad-yolov8-flight.pt: trained from scratch on the
# avoidance simulator's obstacle images (configs/data/synth-flight.yaml, generated on first use) for
# the README's main job, which fine-tunes it briefly and flies it. Reproduce with
#   uad-train recipes/uad-yolov8-flight.yaml
# then uadlib.models.checkpoint.release_checkpoint(best.pt, weights/uad-yolov8-flight.pt) (weights/README.md).
model: uad-yolov8-v4.yaml
data: synth-flight.yaml
imgsz: 320
epochs: 40
batch: 8
nbs: 8 # one optimizer step per batch: 50 steps an epoch
optimizer: AdamW # converges faster than SGD in a run this short (2,000 steps)
lr0: 0.002
momentum: 0.9
weight_decay: 0.0005
warmup_epochs: 1.0
close_mosaic: 5
cache_images: true
workers: 2
seed: 0
name: uad-yolov8-flight
