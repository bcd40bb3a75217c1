# Paper 000 (Du et al., UAD-YOLOv8), Table 3 to a plateau on small obstacles: the ablation from YOLOv8n
# (Base) to UAD-YOLOv8 (V4) on the small-object synthetic set (most obstacles under 32 px at 256 px, as on
# UAD), every arm-seed trained until its validation mAP50 is flat (the mean of its last 5 epochs within
# 1 point of the mean of the 5 before), checked from the end of the 60-epoch schedule on (min_epochs:
# a slow climb meets the rule with the learning rate still high, V3's seed 1 at epoch 45), then up to
# 20 epochs more at its final learning rate for a seed still climbing; three seeds, AdamW with a step per batch (SGD's nominal
# batch of 64 gives too few steps on 240 images). docs/reproductions.md publishes the result.
#   uad-ablate paper000-table3-plateau.yaml --threads 1 --jobs 2
name: paper000-table3-plateau
title: "Paper 000, Table 3 to a plateau: Base, V1-V4 on small obstacles (synthetic, 256 px)"
paper: "Du et al., A Lightweight UAV Visual Obstacle Avoidance Algorithm Based on Improved YOLOv8"
paper_data: uad-obstacle.yaml
paper_train: {imgsz: 640, epochs: 300}
train:
  data: synth-uad-small.yaml
  single_cls: true
  imgsz: 256
  epochs: 60
  extra_epochs: 20
  batch: 8
  nbs: 8
  optimizer: AdamW
  lr0: 0.002
  momentum: 0.937
  weight_decay: 0.0005
  warmup_epochs: 1
  close_mosaic: 0
  cache_images: true
  workers: 0
seeds: 3
plateau: {window: 5, tolerance: 0.01, metric: mAP50, min_epochs: 60}
columns: [P, R, mAP50, mAP50-95, vs_prev, vs_first, params, gflops, gflops_conv, cpu_ms, epochs, train_min, train_loss]
arms:
  - name: Base
    model: uad-yolov8-base.yaml
    paper: {mAP50: 76.9, params (M): 3.01, GFLOPs: 8.1}
  - name: V1
    model: uad-yolov8-v1.yaml
    paper: {mAP50: 78.0, params (M): 1.00, GFLOPs: 10.8}
  - name: V2
    model: uad-yolov8-v2.yaml
    paper: {mAP50: 77.9, params (M): 3.16, GFLOPs: 7.7}
  - name: V3
    model: uad-yolov8-v3.yaml
    paper: {mAP50: 80.0, params (M): 1.08, GFLOPs: 11.0}
  - name: V4
    model: uad-yolov8-v4.yaml
    paper: {mAP50: 80.3, params (M): 0.68, GFLOPs: 5.3}
