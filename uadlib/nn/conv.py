"""Convolution building blocks: Conv (conv + BN + activation), DWConv, Focus, Concat, Upsample."""

from __future__ import annotations

import math

import torch
from torch import nn

from uadlib.nn.activation import ActLike, make_activation
from uadlib.nn.fuse import fuse_conv_bn
from uadlib.registry import BLOCKS, BlockSpec

# BatchNorm settings of the YOLO family (they change outputs, so reference weights need them).
BN_EPS = 1e-3
BN_MOMENTUM = 0.03


def autopad(kernel_size, padding=None, dilation=1):
    """'Same' padding for odd kernels: k // 2 of the dilated kernel, per dimension."""
    if padding is not None:
        return padding
    if isinstance(kernel_size, int):
        return (dilation * (kernel_size - 1) + 1) // 2
    return [(dilation * (k - 1) + 1) // 2 for k in kernel_size]


@BLOCKS.register("Conv", BlockSpec(example=(8, 3, 2)))
class Conv(nn.Module):
    """Conv2d (no bias) -> BatchNorm2d -> activation. (B, C_in, H, W) -> (B, C_out, H/s, W/s)."""

    def __init__(
        self,
        in_chs: int,
        out_chs: int,
        kernel_size=1,
        stride=1,
        padding=None,
        groups: int = 1,
        dilation: int = 1,
        act: ActLike = True,
    ):
        super().__init__()
        self.conv = nn.Conv2d(
            in_chs,
            out_chs,
            kernel_size,
            stride,
            autopad(kernel_size, padding, dilation),
            groups=groups,
            dilation=dilation,
            bias=False,
        )
        self.bn: nn.Module = nn.BatchNorm2d(out_chs, eps=BN_EPS, momentum=BN_MOMENTUM)  # Identity once fused
        self.act = make_activation(act)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))

    def fuse(self) -> None:
        """Fold the BatchNorm into the conv for inference; the BN becomes an identity."""
        if isinstance(self.bn, nn.BatchNorm2d):
            self.conv = fuse_conv_bn(self.conv, self.bn)
            self.bn = nn.Identity()


@BLOCKS.register("DWConv", BlockSpec(example=(16, 3, 1)))
class DWConv(Conv):
    """Depth-wise Conv: groups = gcd(C_in, C_out). (B, C_in, H, W) -> (B, C_out, H/s, W/s)."""

    def __init__(self, in_chs: int, out_chs: int, kernel_size=1, stride=1, dilation: int = 1, act: ActLike = True):
        super().__init__(
            in_chs, out_chs, kernel_size, stride, groups=math.gcd(in_chs, out_chs), dilation=dilation, act=act
        )


@BLOCKS.register("Focus", BlockSpec(example=(8, 3)))
class Focus(nn.Module):
    """Space-to-depth then Conv (the YOLOv5 v1-v5 stem that paper 002 names).

    (B, C_in, H, W) -> (B, 4 C_in, H/2, W/2) -> Conv -> (B, C_out, H/2/s, W/2/s).
    """

    def __init__(
        self, in_chs: int, out_chs: int, kernel_size=1, stride=1, padding=None, groups: int = 1, act: ActLike = True
    ):
        super().__init__()
        self.conv = Conv(in_chs * 4, out_chs, kernel_size, stride, padding, groups, act=act)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = torch.cat((x[..., ::2, ::2], x[..., 1::2, ::2], x[..., ::2, 1::2], x[..., 1::2, 1::2]), 1)
        return self.conv(x)


@BLOCKS.register("Concat", BlockSpec(out="sum", inputs="none", example=(1,), example_inputs=(8, 16)))
class Concat(nn.Module):
    """Concatenate a list of tensors along ``dim`` (channels by default)."""

    def __init__(self, dim: int = 1):
        super().__init__()
        self.dim = dim

    def forward(self, xs: list[torch.Tensor]) -> torch.Tensor:
        return torch.cat(xs, self.dim)


_UPSAMPLE_SPEC = BlockSpec(out="input", inputs="none", example=(None, 2, "nearest"))
BLOCKS.add("nn.Upsample", nn.Upsample, _UPSAMPLE_SPEC)
BLOCKS.add("Upsample", nn.Upsample, _UPSAMPLE_SPEC)
