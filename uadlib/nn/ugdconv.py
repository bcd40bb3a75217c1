"""UGDConv1 / UGDConv2: the unite-Ghost-and-depth-wise-separable convolutions of UAD-YOLOv8.

Paper 000, Section 3.2, Eqs. 7 and 9. Counting convolution weights only (BN and activation are
ignored, as the paper does), for C_in = c and C_out = n (n divisible by 8):

* UGDConv1: ``0.25 n (c + n + 18)`` weights. A Ghost part (1x1 conv c -> n/4, then the cheap
  depth-wise 3x3 on it, whose output is added to the primary features) feeds a depth-wise separable
  part (depth-wise 3x3 on n/4 channels, carrying the stride, then point-wise n/4 -> n):
  c n/4 + 9 n/4 + 9 n/4 + n^2/4.
* UGDConv2: ``0.125 n (c + 4 n + 27)`` weights. The two Ghost sub-parts (1x1 conv c -> n/8 and its
  depth-wise 3x3) are joined in series (concatenated, n/4 channels) into the depth-wise separable
  part (depth-wise 3x3 on n/4, point-wise n/4 -> n), followed by a second, grouped point-wise conv
  (n -> n in 4 groups) because the first point-wise conv changes the channel count:
  c n/8 + 9 n/8 + 9 n/4 + n^2/4 + n^2/4.

The paper's figure is not part of its text; these are the structures its description and
equations admit with exactly those weight counts (see docs/blocks.md).
"""

from __future__ import annotations

import torch
from torch import nn

from uadlib.nn.activation import ActLike
from uadlib.nn.conv import Conv
from uadlib.registry import BLOCKS, BlockSpec


def _check(name: str, out_chs: int, divisor: int) -> None:
    if out_chs % divisor:
        raise ValueError(f"{name}: output channels must be divisible by {divisor}, got {out_chs}")


def ugdconv1_weights(c: int, n: int) -> float:
    """Eq. 7 of paper 000."""
    return 0.25 * n * (c + n + 18)


def ugdconv2_weights(c: int, n: int) -> float:
    """Eq. 9 of paper 000."""
    return 0.125 * n * (c + 4 * n + 27)


@BLOCKS.register("UGDConv1", BlockSpec(example=(32, 3, 2)))
class UGDConv1(nn.Module):
    """Ghost (summed) -> depth-wise separable. (B, c, H, W) -> (B, n, H/s, W/s); Eq. 7 weights.

    ``kernel_size`` is accepted so the block drops in for a ``Conv(n, 3, s)`` row; the depth-wise
    kernels are 3x3 as in the paper.
    """

    def __init__(self, in_chs: int, out_chs: int, kernel_size: int = 3, stride: int = 1, act: ActLike = True):
        super().__init__()
        _check("UGDConv1", out_chs, 4)
        quarter = out_chs // 4
        self.primary = Conv(in_chs, quarter, 1, act=act)
        self.cheap = Conv(quarter, quarter, 3, groups=quarter, act=act)
        self.dw = Conv(quarter, quarter, 3, stride, groups=quarter, act=act)
        self.pw = Conv(quarter, out_chs, 1, act=act)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.primary(x)
        y = y + self.cheap(y)  # (B, n/4, H, W)
        return self.pw(self.dw(y))


@BLOCKS.register("UGDConv2", BlockSpec(example=(32, 3, 1)))
class UGDConv2(nn.Module):
    """Ghost (concatenated in series) -> depth-wise separable -> grouped point-wise.

    (B, c, H, W) -> (B, n, H/s, W/s); Eq. 9 weights.
    """

    def __init__(
        self, in_chs: int, out_chs: int, kernel_size: int = 3, stride: int = 1, act: ActLike = True, groups: int = 4
    ):
        super().__init__()
        _check("UGDConv2", out_chs, 8)
        eighth = out_chs // 8
        self.primary = Conv(in_chs, eighth, 1, act=act)
        self.cheap = Conv(eighth, eighth, 3, groups=eighth, act=act)
        self.dw = Conv(2 * eighth, 2 * eighth, 3, stride, groups=2 * eighth, act=act)
        self.pw = Conv(2 * eighth, out_chs, 1, act=act)
        self.gpw = Conv(out_chs, out_chs, 1, groups=groups, act=act)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.primary(x)
        y = torch.cat((y, self.cheap(y)), 1)  # (B, n/4, H, W)
        return self.gpw(self.pw(self.dw(y)))
