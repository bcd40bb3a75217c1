"""The bidirectional concatenation (BiC) of YOLOv6 3.0's RepBiFPAN neck (Li et al., "YOLOv6 v3.0: A
Full-Scale Reloading", 2023, Fig. 3).

The rest of the original YOLOv6-N network is built from blocks the zoo already has, since they are
the same blocks: the RepVGG block (``RepVGGBlock``: 3x3 + 1x1 + identity branches, each with BN,
re-parameterised into one 3x3 convolution by ``fuse()``), ``RepBlock`` (n RepVGG blocks),
``SimCSPSPPF`` (the CSP-SPPF that ends the N / S backbones) and the efficient decoupled head
``EffiDeHead`` (1x1 stem, one 3x3 Conv and a 1x1 predictor each for boxes and classes), all in
:mod:`uadlib.nn.gold_yolo` (Gold-YOLO took them from YOLOv6 3.0), and ``nn.ConvTranspose2d``
(:mod:`uadlib.nn.transposed`). ``configs/models/yolov6n-3.0.yaml`` wires them.
"""

from __future__ import annotations

import torch
from torch import nn

from uadlib.nn.activation import ActLike
from uadlib.nn.conv import Conv
from uadlib.registry import BLOCKS, BlockSpec

RELU = "ReLU"  # every neck conv of the N / S models (ConvBNReLU in the authors' layout)


@BLOCKS.register("BiC", BlockSpec(out="input", inputs="list", example=(8, 16, 8, 1), example_inputs=(8, 16, 8)))
class BiC(nn.Module):
    """Bidirectional concatenation: one top-down level of RepBiFPAN that also sees the finer level.

    ``from`` lists [upper, this, lower]: the coarser map (already C_out channels, e.g. the reduced
    P5), the map of this level (C_this) and the finer map (C_low). With ``scale`` s (2 between
    YOLOv6's levels)::

        up   = ConvTranspose2d(C_out, C_out, kernel s, stride s, bias)(upper)     # s x larger
        mid  = Conv1x1(C_this -> C_out)(this)
        down = Conv3x3 stride s(C_out -> C_out)(Conv1x1(C_low -> C_out)(lower))    # s x smaller
        out  = Conv1x1(3 C_out -> C_out)(cat(up, mid, down))

    (B, C_out, H/s, W/s), (B, C_this, H, W), (B, C_low, s H, s W) -> (B, C_out, H, W). The Convs
    are Conv + BN + activation (ReLU by default). ``scale`` 1 joins maps of equal size (the block
    sweep's example); every YOLOv6 layout uses 2. The input widths are arguments because the
    builder hands multi-input blocks no channel counts; a mismatch is reported by the model's
    build-time dry run.
    """

    def __init__(self, c_up: int, c_this: int, c_low: int, scale: int = 2, act: ActLike = RELU):
        super().__init__()
        if scale < 1:
            raise ValueError(f"BiC: scale must be a positive integer, got {scale}")
        self.upsample = nn.ConvTranspose2d(c_up, c_up, scale, scale, bias=True)
        self.cv1 = Conv(c_this, c_up, 1, act=act)
        self.cv2 = Conv(c_low, c_up, 1, act=act)
        self.downsample = Conv(c_up, c_up, 3, scale, act=act)
        self.cv3 = Conv(3 * c_up, c_up, 1, act=act)

    def forward(self, xs: list[torch.Tensor]) -> torch.Tensor:
        upper, this, lower = xs
        parts = (self.upsample(upper), self.cv1(this), self.downsample(self.cv2(lower)))
        return self.cv3(torch.cat(parts, 1))
