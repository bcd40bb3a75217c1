# Paper 000 (Du et al., UAD-YOLOv8), Table 2: UAD-YOLOv8 against other detectors, all trained
# alike on UAD (one 'obstacle' class). Every row of the paper's table has an arm, in its order.
# YOLOv6n is the original v3.0 network (yolov6n-3.0.yaml, the paper's 4.63 M); the widely used
# YOLOv8-style re-implementation (yolov6n.yaml) and YOLO11n, not in the paper's table, follow for
# reference. docs/models.md gives each config's counts beside the paper's.
# Training as in paper000-table3.yaml: the synthetic obstacle set by default, --paper-data for UAD.
name: paper000-table2
title: "Paper 000, Table 2: comparison of detectors on obstacle detection"
paper: "Du et al., A Lightweight UAV Visual Obstacle Avoidance Algorithm Based on Improved YOLOv8"
paper_data: uad-obstacle.yaml
paper_train: {imgsz: 640, epochs: 300}
train:
  data: synth-uad-obstacle.yaml
  single_cls: true
  imgsz: 320
  epochs: 50
  batch: 8
  optimizer: SGD
  lr0: 0.01
  momentum: 0.937
  weight_decay: 0.0005
seeds: 3
arms:
  - name: Gold-YOLOn
    model: gold-yolo-n.yaml
    paper: {P: 81.8, R: 69.7, F1: 0.753, mAP50: 75.7, mAP50-95: 48.8, params (M): 5.61, size (MB): 12.0, GFLOPs: 12.1, FPS: 13}
  - name: YOLOv5n
    model: yolov5n.yaml
    paper: {P: 82.9, R: 69.1, F1: 0.754, mAP50: 76.7, mAP50-95: 47.2, params (M): 1.76, size (MB): 3.4, GFLOPs: 4.1, FPS: 102}
  - name: YOLOv6n
    model: yolov6n-3.0.yaml
    paper: {P: 78.1, R: 71.2, F1: 0.745, mAP50: 75.4, mAP50-95: 48.4, params (M): 4.63, size (MB): 10.0, GFLOPs: 11.3, FPS: 13}
  - name: YOLOv7-tiny
    model: yolov7-tiny.yaml
    paper: {P: 73.5, R: 65.0, F1: 0.690, mAP50: 70.2, mAP50-95: 41.0, params (M): 6.01, size (MB): 12.3, GFLOPs: 13.1, FPS: 52}
  - name: YOLOv8n
    model: yolov8n.yaml
    paper: {P: 80.4, R: 71.9, F1: 0.759, mAP50: 76.9, mAP50-95: 51.0, params (M): 3.01, size (MB): 6.3, GFLOPs: 8.1, FPS: 105}
  - name: YOLOv9t
    model: yolov9t.yaml
    paper: {P: 80.5, R: 73.3, F1: 0.767, mAP50: 79.2, mAP50-95: 53.1, params (M): 1.88, size (MB): 4.4, GFLOPs: 7.1, FPS: 48}
  - name: YOLOv10n
    model: yolov10n.yaml
    paper: {P: 75.8, R: 70.7, F1: 0.732, mAP50: 75.6, mAP50-95: 49.5, params (M): 2.70, size (MB): 5.8, GFLOPs: 8.2, FPS: 72}
  - name: UAD-YOLOv8
    model: uad-yolov8-v4.yaml
    paper: {P: 80.7, R: 73.8, F1: 0.771, mAP50: 80.3, mAP50-95: 52.6, params (M): 0.68, size (MB): 1.7, GFLOPs: 5.3, FPS: 90}
  - name: YOLOv6n-v8style
    model: yolov6n.yaml
    note: the YOLOv8-style re-implementation of YOLOv6n, not the paper's network
  - name: YOLO11n
    model: yolo11n.yaml
    note: not in the paper's table
