# YOLOv6-N of release 3.0 (Li et al., "YOLOv6 v3.0: A Full-Scale Reloading", 2023) after the authors'
# configs/yolov6n.py: EfficientRep backbone (RepVGG blocks, fuse_P2, SimCSPSPPF), RepBiFPAN neck (BiC
# top-down levels, RepBlocks, ReLU) and the efficient decoupled head on P3-P5. The authors scale base
# lists by depth 0.33 / width 0.25 in code; the rows carry the scaled values (BiC rows name their input
# widths, so no scales here). The head regresses 17-bin DFL distances (the authors' use_dfl=True,
# reg_max=16 setting) so that the zoo's v8 objective trains it; the deployed N head regresses plain
# distances (EffiDeHead reg_max 1). Not the YOLOv8-style yolov6n.yaml; see docs/blocks-comparison.md.
nc: 80
activation: nn.ReLU()

backbone:
  # [from, repeats, module, args]
  - [-1, 1, RepVGGBlock, [16, 3, 2]] # 0-P1/2 stem
  - [-1, 1, RepVGGBlock, [32, 3, 2]] # 1-P2/4
  - [-1, 2, RepBlock, [32]] # 2 C2
  - [-1, 1, RepVGGBlock, [64, 3, 2]] # 3-P3/8
  - [-1, 4, RepBlock, [64]] # 4 C3
  - [-1, 1, RepVGGBlock, [128, 3, 2]] # 5-P4/16
  - [-1, 6, RepBlock, [128]] # 6 C4
  - [-1, 1, RepVGGBlock, [256, 3, 2]] # 7-P5/32
  - [-1, 2, RepBlock, [256]] # 8
  - [-1, 1, SimCSPSPPF, [256, 5]] # 9 C5

head:
  - [-1, 1, Conv, [64, 1, 1]] # 10 reduce C5 (fpn_out0)
  - [[10, 6, 4], 1, BiC, [64, 128, 64]] # 11 BiC at P4: [upper C5 reduced, this C4, lower C3]
  - [-1, 4, RepBlock, [64]] # 12
  - [-1, 1, Conv, [32, 1, 1]] # 13 reduce (fpn_out1)
  - [[13, 4, 2], 1, BiC, [32, 64, 32]] # 14 BiC at P3: [upper, this C3, lower C2]
  - [-1, 4, RepBlock, [32]] # 15 P3 (output, stride 8)
  - [-1, 1, Conv, [32, 3, 2]] # 16
  - [[-1, 13], 1, Concat, [1]] # 17 cat fpn_out1
  - [-1, 4, RepBlock, [64]] # 18 N4 (output, stride 16)
  - [-1, 1, Conv, [64, 3, 2]] # 19
  - [[-1, 10], 1, Concat, [1]] # 20 cat fpn_out0
  - [-1, 4, RepBlock, [128]] # 21 N5 (output, stride 32)
  - [[15, 18, 21], 1, EffiDeHead, [nc, 17, {act: SiLU}]] # 22 EffiDeHead(P3, N4, N5), SiLU as the authors'
