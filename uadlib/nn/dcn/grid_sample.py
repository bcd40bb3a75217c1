"""The grid_sample strategy: ``F.grid_sample`` per (tap, offset group) plane, the mask, one GEMM.

Faster forward + backward than the gather with few channels per offset group; exports to the ONNX
``GridSample`` operator (opset 16).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from uadlib.nn.dcn.geometry import _base_grid


def _conv_grid_sample(
    x: Tensor,
    offset: Tensor,
    weight: Tensor,
    mask: Tensor | None,
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
    groups: int,
    offset_groups: int,
    out_hw: tuple[int, int],
) -> Tensor:
    """grid_sample strategy: one sampled plane per (offset group, tap), mask, then one batched GEMM.

    The default while autograd records and for ONNX export; returns (B, C_out, H_out, W_out).
    """
    b, c_in, h, w = x.shape
    c_out, cpg, kh, kw = weight.shape
    taps, (ho, wo) = kh * kw, out_hw
    by, bx = _base_grid(out_hw, (kh, kw), stride, padding, dilation, offset)
    by, bx = by.permute(2, 3, 0, 1), bx.permute(2, 3, 0, 1)  # (1, K, Ho, Wo)
    off = offset.view(b * offset_groups, taps, 2, ho, wo)
    # Pixel index -> grid_sample's normalised coordinate (align_corners=False: -1 and 1 are the outer
    # edges of the border pixels); padding_mode="zeros" zeroes each neighbour outside the image.
    gx = (off[:, :, 1] + bx) * (2.0 / w) + (1.0 / w - 1.0)
    gy = (off[:, :, 0] + by) * (2.0 / h) + (1.0 / h - 1.0)
    grid = gx.new_empty(*gx.shape, 2)  # filled in place: faster than stacking on the last axis
    grid[..., 0], grid[..., 1] = gx, gy
    grid = grid.view(b * offset_groups, taps * ho, wo, 2)
    col = F.grid_sample(
        x.reshape(b * offset_groups, c_in // offset_groups, h, w),
        grid,
        mode="bilinear",
        padding_mode="zeros",
        align_corners=False,
    )  # (B*G, C/G, K*Ho, Wo)
    col = col.view(b, offset_groups, c_in // offset_groups, taps, ho * wo)
    if mask is not None:
        col = col * mask.view(b, offset_groups, 1, taps, ho * wo)
    col = col.reshape(b, groups, cpg * taps, ho * wo)
    out = torch.matmul(weight.reshape(groups, c_out // groups, cpg * taps), col)
    return out.view(b, c_out, ho, wo)
