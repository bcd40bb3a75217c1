"""CBAM (Woo et al., ECCV 2018) and CBAMC3 (paper 002): channel then spatial attention."""

from __future__ import annotations

import torch
from torch import nn

from uadlib.nn.activation import ActLike
from uadlib.nn.block import C3
from uadlib.registry import BLOCKS, BlockSpec


class ChannelAttention(nn.Module):
    """Shared 2-layer MLP (1x1 convs, no bias) on average- and max-pooled descriptors, sigmoid.

    (B, C, H, W) -> (B, C, H, W) reweighted per channel; 2 C^2 / r weights.
    """

    def __init__(self, chs: int, reduction: int = 16):
        super().__init__()
        hidden = max(chs // reduction, 1)
        self.mlp = nn.Sequential(
            nn.Conv2d(chs, hidden, 1, bias=False), nn.ReLU(inplace=True), nn.Conv2d(hidden, chs, 1, bias=False)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        avg = self.mlp(x.mean((2, 3), keepdim=True))
        mx = self.mlp(x.amax((2, 3), keepdim=True))
        return x * torch.sigmoid(avg + mx)


class SpatialAttention(nn.Module):
    """k x k conv (no bias) over the channel-wise mean and max maps, sigmoid.

    (B, C, H, W) -> (B, C, H, W) reweighted per position; 2 k^2 weights.
    """

    def __init__(self, kernel_size: int = 7):
        super().__init__()
        if kernel_size % 2 == 0:
            raise ValueError(f"SpatialAttention: kernel_size must be odd, got {kernel_size}")
        self.conv = nn.Conv2d(2, 1, kernel_size, padding=kernel_size // 2, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        desc = torch.cat((x.mean(1, keepdim=True), x.amax(1, keepdim=True)), 1)
        return x * torch.sigmoid(self.conv(desc))


@BLOCKS.register("CBAM", BlockSpec(out="input", example=(7,)))
class CBAM(nn.Module):
    """Convolutional block attention: channel attention, then spatial attention (paper 004, Fig. 4).

    (B, C, H, W) -> (B, C, H, W); 2 C^2 / reduction + 2 kernel^2 weights (8,290 for C = 256).
    """

    def __init__(self, chs: int, kernel_size: int = 7, reduction: int = 16):
        super().__init__()
        self.channel = ChannelAttention(chs, reduction)
        self.spatial = SpatialAttention(kernel_size)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.spatial(self.channel(x))


@BLOCKS.register("CBAMC3", BlockSpec(repeats=True, example=(16,)))
class CBAMC3(C3):
    """C3 whose bottleneck path ends in CBAM (paper 002): cv3(cat(CBAM(m(cv1 x)), cv2 x)).

    (B, C_in, H, W) -> (B, C_out, H, W).
    """

    def __init__(
        self,
        in_chs: int,
        out_chs: int,
        n: int = 1,
        shortcut: bool = True,
        groups: int = 1,
        expansion: float = 0.5,
        act: ActLike = True,
        kernel_size: int = 7,
        reduction: int = 16,
    ):
        super().__init__(in_chs, out_chs, n, shortcut, groups, expansion, act)
        self.m.append(CBAM(int(out_chs * expansion), kernel_size, reduction))
