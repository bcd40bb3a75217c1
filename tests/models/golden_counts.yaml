# One table of pinned counts for every zoo config (tests/models/test_models_golden.py).
# params: exact. gflops_conv: conv/linear modules only (the papers' convention), gflops: all
# operators; both at 640x640, batch 1, pinned to 0.5 %. paper: the figure the source names.
yolov8n.yaml:
  - {nc: 80, params: 3157200, gflops_conv: 8.744, gflops: 8.765, reference_gflops: 8.86}
  - {nc: 1, params: 3011043, gflops_conv: 8.083, gflops: 8.103, reference_gflops: 8.19}
  - {nc: 4, params: 3011628}
yolov8n-obb.yaml:
  - {nc: 15, params: 3085440, gflops_conv: 8.343, gflops: 8.364, reference_gflops: 8.45}
  - {nc: 5, params: 3083490, gflops_conv: 8.332, gflops: 8.353, reference_gflops: 8.44}
  - {nc: 2, params: 3082905}
yolov8n-p2.yaml:
  - {nc: 1, params: 2926692, gflops_conv: 12.177, gflops: 12.211, reference_gflops: 12.35}
yolov5s.yaml:
  - {nc: 80, params: 7235389, gflops_conv: 16.434, gflops: 16.472, reference_gflops: 16.5}
  - {nc: 1, params: 7022326}
# Research variants (paper 000 Table 3, paper 004 Tables 5-6, paper 002 Table 2).
uad-yolov8-base.yaml:
  - {nc: 1, params: 3011043, gflops_conv: 8.083, gflops: 8.103}
uad-yolov8-v1.yaml:
  - {nc: 1, params: 988771, gflops_conv: 10.741, gflops: 10.783, reference_gflops: 10.95}
uad-yolov8-v2.yaml:
  - {nc: 1, params: 3162945, gflops_conv: 7.650, gflops: 8.955}
uad-yolov8-v3.yaml:
  - {nc: 1, params: 1076521, gflops_conv: 10.905, gflops: 12.331}
uad-yolov8-v4.yaml:
  - {nc: 1, params: 681185, gflops_conv: 5.266, gflops: 6.694}
yolov8n-obb-cbam.yaml:
  - {nc: 5, params: 3091780, gflops_conv: 8.333, gflops: 8.354}
  - {nc: 2, params: 3091195}
yolov8n-obb-cbam-dyhead.yaml:
  - {nc: 5, params: 3317108, gflops_conv: 9.005, gflops: 14.829}
  - {nc: 2, params: 3316523}
# yolov8n-obb-dyhead: paper 004 Table 4's "Baseline + Dyhead" (3.323 M, 7.716 G)
yolov8n-obb-dyhead.yaml:
  - {nc: 5, params: 3308818, gflops_conv: 9.005, gflops: 14.828, paper: "3.323 M, 7.716"}
yolov5s-cbamc3-gelu.yaml:
  - {nc: 1, params: 7033598, gflops_conv: 15.761, gflops: 15.804}
  - {nc: 80, params: 7246661}
# Comparison zoo, paper 000 Table 2 and today's baseline (YOLOv6n, YOLOv9t, YOLO11n ...).
# yolo11n reference_gflops: the reference implementation's published 6.5 (fused, nc=80).
yolo11n.yaml:
  - {nc: 80, params: 2624080, gflops_conv: 6.481, gflops: 6.568, reference_gflops: 6.5}
  - {nc: 1, params: 2590035, gflops_conv: 6.311, gflops: 6.396}
# yolov6n reference_gflops: the re-implementation's counter at nc=1 (11.9); the original v6 3.0
# layout is another network (paper 000 Table 2: 4.63 M, 11.3; its authors: 4.7 M, 11.4).
yolov6n.yaml:
  - {nc: 80, params: 4500080, gflops_conv: 12.927, gflops: 12.946}
  - {nc: 1, params: 4238243, gflops_conv: 11.697, gflops: 11.715, reference_gflops: 11.9, paper: "4.63 M, 11.3 (original layout)"}
# yolov9t: gflops (all operators) is of the fused model, whose RepConvs lost their 1x1 branch, hence
# below gflops_conv. The authors' 2.0 M / 7.7 G (nc=80) and paper 000's 1.88 M (fused) are of the
# original repository's layout, whose head groups its box-branch convolutions.
yolov9t.yaml:
  - {nc: 80, params: 2128720, gflops_conv: 8.311, gflops: 8.262}
  - {nc: 1, params: 2005603, gflops_conv: 7.679, gflops: 7.629, paper: "1.88 M, 7.1 (fused, original layout)"}
# yolov10n: params count both head branches (what trains and what checkpoints hold); GFLOPs are of
# the eval forward, which runs the one-to-one branch only. reference_gflops: the authors' 6.7 (nc=80).
yolov10n.yaml:
  - {nc: 80, params: 2775520, gflops_conv: 6.698, gflops: 6.784, reference_gflops: 6.7}
  - {nc: 1, params: 2707430, gflops_conv: 6.527, gflops: 6.612, paper: "2.70 M"}
# yolov7-tiny: the authors' layout; reference_gflops: the YOLOv7 paper's 13.8 (YOLOv7-tiny-SiLU, 6.2 M,
# nc=80; fused here 6,219,709) and paper 000 Table 2's 13.1 (nc=1; 6.01 M).
yolov7-tiny.yaml:
  - {nc: 80, params: 6228762, gflops_conv: 13.701, gflops: 13.756, reference_gflops: 13.8}
  - {nc: 1, params: 6014988, gflops_conv: 13.021, gflops: 13.073, reference_gflops: 13.1, paper: "6.01 M"}
# gold-yolo-n: gflops (all operators) is of the fused model, whose RepVGG blocks lost their 1x1 and
# identity branches; paper 000's 5.61 M / 12.1 (and the authors' 5.6 M / 12.1) count that fused
# network: 5,615,648 parameters here (tests/models/test_models_v7_gold.py).
gold-yolo-n.yaml:
  - {nc: 80, params: 6077101, gflops_conv: 13.291, gflops: 12.182}
  - {nc: 1, params: 6059168, gflops_conv: 13.235, gflops: 12.125, paper: "5.61 M, 12.1 (fused)"}
# Comparison zoo, paper 004 Tables 2 and 4 (OBB attention modules and detection heads).
# paper: Params (M) of paper 004 at nc=5 (DroneVehicle), paper_gflops its GFLOPs (a thop-style counter).
# LADH: the documented depthwise-separable layout counts 2.40 M, not the paper's 3.128 M (docs/blocks-obb.md).
yolov8n-obb-ca.yaml:
  - {nc: 5, params: 3090170, gflops_conv: 8.333, gflops: 8.354, paper: 3.09, paper_gflops: 8.453}
  - {nc: 2, params: 3089585}
yolov8n-obb-shuffle.yaml:
  - {nc: 5, params: 3083586, gflops_conv: 8.332, gflops: 8.354, paper: 3.083, paper_gflops: 8.446}
  - {nc: 2, params: 3083001}
yolov8n-obb-gam.yaml:
  - {nc: 5, params: 3518946, gflops_conv: 8.680, gflops: 8.701, paper: 3.518, paper_gflops: 8.794}
  - {nc: 2, params: 3518361}
yolov8n-obb-lscd.yaml:
  - {nc: 5, params: 2381403, gflops_conv: 6.589, gflops: 6.619, paper: 2.381, paper_gflops: 6.727}
  - {nc: 2, params: 2381208}
yolov8n-obb-lsdecd.yaml:
  - {nc: 5, params: 2597323, gflops_conv: 5.312, gflops: 6.619, paper: 2.597, paper_gflops: 5.406}
  - {nc: 2, params: 2597128}
yolov8n-obb-ladh.yaml:
  - {nc: 5, params: 2401506, gflops_conv: 5.728, gflops: 5.750, paper: 3.128, paper_gflops: 8.081}
  - {nc: 2, params: 2400921}
# yolov6n-3.0: the original YOLOv6-N (release 3.0) with the zoo's 17-bin DFL head; gflops (all operators)
# is of the fused model (RepVGG branches merged). Paper 000's 4.63 M / 11.3 counts the deployed network:
# 4,643,552 fused here, 4,629,007 with the authors' plain-distance head (tests/models/test_models_yolov6_v3.py).
yolov6n-3.0.yaml:
  - {nc: 80, params: 5072781, gflops_conv: 12.421, gflops: 11.383}
  - {nc: 1, params: 5054848, gflops_conv: 12.365, gflops: 11.326, paper: "4.63 M, 11.3 (fused, deployed head)"}
