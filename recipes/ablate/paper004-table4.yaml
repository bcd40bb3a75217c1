# Paper 004 (Wu et al., landing on a moving platform): trained as Section 4.3 states (200 epochs,
# a 5-epoch warm-up, weight decay 3e-4, from scratch, 640 x 480 input: square 640 here) with
# --paper-data; by default on the synthetic top-down landing set (oriented boxes of vehicles and
# the landing mark, generated on first use) at its native 320 px with a CPU-sized number of epochs.
# Table 4: detection heads in place of the OBB head (on VisDrone/DroneVehicle), every row of the
# paper's table; "Baseline + Dyhead" is DyHead without CBAM (yolov8n-obb-dyhead.yaml).
name: paper004-table4
title: "Paper 004, Table 4: YOLOv8n-OBB with different detection heads"
paper_data: dronevehicle.yaml
paper: "Wu et al., High-Precision Landing on a Moving Platform Based on Drone Vision Using YOLO Algorithm"
paper_train: {imgsz: 640, epochs: 200}
train:
  data: synth-landing.yaml
  imgsz: 320
  epochs: 50
  warmup_epochs: 5
  weight_decay: 0.0003
seeds: 3
arms:
  - name: Baseline
    model: yolov8n-obb.yaml
    paper: {params (M): 3.083, GFLOPs: 8.441, mAP50: 74.301, mAP50-95: 50.511, P: 74.931, R: 70.4}
  - name: +LSCD
    model: yolov8n-obb-lscd.yaml
    paper: {params (M): 2.381, GFLOPs: 6.727, mAP50: 72.542, mAP50-95: 50.421, P: 70.954, R: 68.9}
  - name: +LSDECD
    model: yolov8n-obb-lsdecd.yaml
    paper: {params (M): 2.597, GFLOPs: 5.406, mAP50: 74.761, mAP50-95: 53.308, P: 73.949, R: 72.6}
  - name: +LADH
    model: yolov8n-obb-ladh.yaml
    paper: {params (M): 3.128, GFLOPs: 8.081, mAP50: 69.451, mAP50-95: 48.337, P: 71.857, R: 69.9}
  - name: +DyHead
    model: yolov8n-obb-dyhead.yaml
    paper: {params (M): 3.323, GFLOPs: 7.716, mAP50: 77.315, mAP50-95: 53.078, P: 76.596, R: 72.8}
