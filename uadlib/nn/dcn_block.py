"""Blocks built on the modulated deformable convolution: DCNv2 (conv + BN + act), C2f-DCNv2."""

from __future__ import annotations

import torch
from torch import nn

from uadlib.nn.activation import ActLike, make_activation
from uadlib.nn.block import Bottleneck, C2f
from uadlib.nn.conv import BN_EPS, BN_MOMENTUM, autopad
from uadlib.nn.dcn import ModulatedDeformConv2d
from uadlib.nn.fuse import fold_bn_into_weight
from uadlib.registry import BLOCKS, BlockSpec


@BLOCKS.register("DCNv2", BlockSpec(example=(16, 3, 1)))
class DCNv2(nn.Module):
    """Modulated deformable conv -> BN -> activation, with its own offset/mask predictor.

    (B, C_in, H, W) -> (B, C_out, H/s, W/s). ``conv_offset`` is a k x k conv with bias predicting
    2 k^2 offsets (dy, dx per tap, torchvision layout) then k^2 mask logits (sigmoid); it starts at
    zero, so a fresh block computes the plain convolution with every mask at 0.5.
    """

    def __init__(
        self,
        in_chs: int,
        out_chs: int,
        kernel_size: int = 3,
        stride: int = 1,
        padding=None,
        groups: int = 1,
        dilation: int = 1,
        act: ActLike = True,
    ):
        super().__init__()
        pad = autopad(kernel_size, padding, dilation)
        taps = kernel_size * kernel_size
        self.conv_offset = nn.Conv2d(in_chs, 3 * taps, kernel_size, stride, pad, dilation=dilation, bias=True)
        nn.init.zeros_(self.conv_offset.weight)
        if self.conv_offset.bias is not None:  # always: the predictor is built with bias=True
            nn.init.zeros_(self.conv_offset.bias)
        self.conv = ModulatedDeformConv2d(in_chs, out_chs, kernel_size, stride, pad, dilation, groups, bias=False)
        self.bn: nn.Module = nn.BatchNorm2d(out_chs, eps=BN_EPS, momentum=BN_MOMENTUM)  # nn.Identity once fused
        self.act = make_activation(act)
        self.taps = taps

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        pred = self.conv_offset(x)
        offset, mask = pred[:, : 2 * self.taps], pred[:, 2 * self.taps :].sigmoid()
        return self.act(self.bn(self.conv(x, offset, mask)))

    def fuse(self) -> None:
        """Fold the BatchNorm into the deformable conv's weight and bias (it is linear in both)."""
        if isinstance(self.bn, nn.BatchNorm2d):
            w, b = fold_bn_into_weight(self.conv.weight, self.conv.bias, self.bn)
            self.conv.weight = nn.Parameter(w, requires_grad=False)
            self.conv.bias = nn.Parameter(b, requires_grad=False)
            self.bn = nn.Identity()


class DCNBottleneck(Bottleneck):
    """Bottleneck whose second 3x3 conv is a DCNv2 (same weight shape, no bias, then BN + act)."""

    def second_conv(self, in_chs: int, out_chs: int, kernel_size, groups: int, act: ActLike) -> nn.Module:
        return DCNv2(in_chs, out_chs, kernel_size, 1, groups=groups, act=act)


@BLOCKS.register("C2f_DCNv2", BlockSpec(repeats=True, example=(16, True)))
class C2fDCNv2(C2f):
    """C2f with deformable bottlenecks (paper 000, Fig. 2). (B, C_in, H, W) -> (B, C_out, H, W)."""

    def __init__(
        self,
        in_chs: int,
        out_chs: int,
        n: int = 1,
        shortcut: bool = False,
        groups: int = 1,
        expansion: float = 0.5,
        act: ActLike = True,
    ):
        super().__init__(in_chs, out_chs, n, shortcut, groups, expansion, act, bottleneck=DCNBottleneck)
