"""Folding BatchNorm into the convolution before it (inference only)."""

from __future__ import annotations

from typing import cast

import torch
from torch import nn

_Pair = tuple[int, int]


@torch.no_grad()
def fold_bn_into_weight(weight: torch.Tensor, bias: torch.Tensor | None, bn: nn.BatchNorm2d):
    """BN(conv(x)) == conv'(x) with w' = w * g / sqrt(v + eps), b' = (b - m) * g / sqrt(v + eps) + beta."""
    mean, var = bn.running_mean, bn.running_var
    if mean is None or var is None:
        raise ValueError("cannot fold a BatchNorm without running statistics (track_running_stats=False)")
    scale = bn.weight / torch.sqrt(var + bn.eps)
    fused_w = weight * scale.view(-1, *([1] * (weight.dim() - 1)))
    base = bias if bias is not None else torch.zeros_like(mean)
    fused_b = (base - mean) * scale + bn.bias
    return fused_w, fused_b


@torch.no_grad()
def fuse_conv_bn(conv: nn.Conv2d, bn: nn.BatchNorm2d) -> nn.Conv2d:
    """A new Conv2d (with bias) computing bn(conv(x)) in eval mode."""
    # Conv2d stores kernel_size, stride, dilation (and padding, unless a mode string) as 2-tuples, though its
    # attributes are annotated tuple[int, ...] (shared with the 1-d and 3-d convs)
    fused = nn.Conv2d(
        conv.in_channels,
        conv.out_channels,
        cast(_Pair, conv.kernel_size),
        cast(_Pair, conv.stride),
        cast("str | _Pair", conv.padding),
        cast(_Pair, conv.dilation),
        conv.groups,
        bias=True,
        padding_mode=conv.padding_mode,
        device=conv.weight.device,
        dtype=conv.weight.dtype,
    )
    w, b = fold_bn_into_weight(conv.weight, conv.bias, bn)
    fused.weight.copy_(w)
    assert fused.bias is not None  # built with bias=True
    fused.bias.copy_(b)
    return fused.requires_grad_(False)
