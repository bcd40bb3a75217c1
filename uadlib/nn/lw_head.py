"""Lw-Detect: the lightweight detection head of UAD-YOLOv8 (paper 000, Section 3.2, Fig. 4)."""

from __future__ import annotations

from torch import nn

from uadlib.nn.activation import ActLike
from uadlib.nn.head import HEAD_SPEC, Detect, HeadSpecArgs
from uadlib.nn.ugdconv import UGDConv2
from uadlib.registry import BLOCKS, BlockSpec

_LW_SPEC: HeadSpecArgs = {**HEAD_SPEC, "example_inputs": (16, 32)}


@BLOCKS.register("LwDetect", BlockSpec(example=(3,), **_LW_SPEC))
class LwDetect(Detect):
    """Detect with each branch cut to one UGDConv2 (replacing the two 3x3 Convs) and the 1x1 predictor.

    Per level: (B, ch[i], H_i, W_i) -> (B, 4 reg_max + nc, H_i, W_i); decoding, DFL and bias
    initialisation are those of Detect.
    """

    def box_branch(self, in_chs: int, hidden: int, act: ActLike) -> nn.Module:
        return nn.Sequential(UGDConv2(in_chs, hidden, act=act), nn.Conv2d(hidden, 4 * self.reg_max, 1))

    def cls_branch(self, in_chs: int, hidden: int, act: ActLike) -> nn.Module:
        return nn.Sequential(UGDConv2(in_chs, hidden, act=act), nn.Conv2d(hidden, self.nc, 1))
