# Paper 004 (Wu et al., landing on a moving platform), Table 5 to a plateau: YOLOv8n-OBB, + CBAM and
# + CBAM + DyHead on the synthetic top-down landing set (oriented boxes, 320 px), every arm-seed trained
# until its validation mAP50 is flat (the mean of its last 5 epochs within 1 point of the mean of the 5
# before), checked from the end of the 60-epoch schedule on (min_epochs: the landing set's curves swing
# by several points an epoch and met the rule at epochs 26 and 37 while the learning rate was still at
# 40-58 % of lr0), then up to 20 epochs more at its final learning rate for a seed still climbing; three
# seeds, AdamW with a step per batch. docs/reproductions.md publishes the result.
#   uad-ablate paper004-table5-plateau.yaml --threads 1 --jobs 2
name: paper004-table5-plateau
title: "Paper 004, Table 5 to a plateau: YOLOv8n-OBB, +CBAM, +CBAM+DyHead (synthetic landing, 320 px)"
paper: "Wu et al., High-Precision Landing on a Moving Platform Based on Drone Vision Using YOLO Algorithm"
paper_data: dronevehicle.yaml
paper_train: {imgsz: 640, epochs: 200}
train:
  data: synth-landing.yaml
  imgsz: 320
  epochs: 60
  extra_epochs: 20
  batch: 8
  nbs: 8
  optimizer: AdamW
  lr0: 0.002
  momentum: 0.937
  weight_decay: 0.0003
  warmup_epochs: 1
  close_mosaic: 0
  cache_images: true
  workers: 0
seeds: 3
plateau: {window: 5, tolerance: 0.01, metric: mAP50, min_epochs: 60}
columns: [P, R, mAP50, mAP50-95, vs_prev, vs_first, params, gflops, gflops_conv, cpu_ms, epochs, train_min, train_cpu_min, train_loss]
arms:
  - name: YOLOv8n-OBB
    model: yolov8n-obb.yaml
    paper: {params (M): 3.083, GFLOPs: 8.441, mAP50: 74.291, mAP50-95: 50.501}
  - name: +CBAM
    model: yolov8n-obb-cbam.yaml
    paper: {params (M): 3.092, GFLOPs: 8.462, mAP50: 75.401, mAP50-95: 51.391}
  - name: +CBAM+DyHead
    model: yolov8n-obb-cbam-dyhead.yaml
    paper: {params (M): 3.332, GFLOPs: 7.711, mAP50: 76.891, mAP50-95: 52.712}
