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


def _conv_grid_sample_expanded(
    x: Tensor,
    offset: Tensor,
    weight: Tensor,
    bias: Tensor | None,
    mask: Tensor | None,
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
    groups: int,
    offset_groups: int,
    out_hw: tuple[int, int],
) -> Tensor:
    """Export form: one grid_sample laid out as an expanded image, then one conv with stride (kh, kw).

    Sampling points are ordered (output row, tap row, output column, tap column), so the sampled
    planes *are* an image of size (kh H_out, kw W_out) whose (kh, kw) blocks are the im2col columns:
    a strided ``F.conv2d`` (ONNX ``Conv``, bias included) replaces the reshapes and the ``MatMul`` of
    :func:`_conv_grid_sample`.  Same values within float rounding; used only for ONNX export
    (``onnx_op="GridSampleConv"``), never by training.  Returns (B, C_out, H_out, W_out).
    """
    b, c_in, h, w = x.shape
    kh, kw = weight.shape[2:]
    (ho, wo), g = out_hw, offset_groups
    dev, dt = x.device, x.dtype
    # Undeformed positions in grid_sample's normalised frame (align_corners=False), (x, y) last: an x
    # term (1, 1, Wo, kw, 2) and a y term (Ho, kh, 1, 1, 2), small constants that broadcast.
    oy = torch.arange(ho, device=dev, dtype=dt) * stride[0] - padding[0]
    ox = torch.arange(wo, device=dev, dtype=dt) * stride[1] - padding[1]
    ky = torch.arange(kh, device=dev, dtype=dt) * dilation[0]
    kx = torch.arange(kw, device=dev, dtype=dt) * dilation[1]
    by = (oy.view(ho, 1, 1, 1) + ky.view(1, kh, 1, 1)) * (2.0 / h) + (1.0 / h - 1.0)
    bx = (ox.view(1, 1, wo, 1) + kx.view(1, 1, 1, kw)) * (2.0 / w) + (1.0 / w - 1.0)
    base_y = torch.stack((torch.zeros_like(by), by), dim=-1)
    base_x = torch.stack((bx, torch.zeros_like(bx)), dim=-1)
    scale = torch.tensor([2.0 / w, 2.0 / h], device=dev, dtype=dt)
    # (B*G, kh, kw, (dy, dx), Ho, Wo) -> (dx, dy) by one reversed slice, then (B*G, Ho, kh, Wo, kw, 2).
    off = offset.view(b * g, kh, kw, 2, ho, wo).flip(3).permute(0, 4, 1, 5, 2, 3)
    grid = (off * scale + base_y + base_x).reshape(b * g, ho * kh, wo * kw, 2)
    col = F.grid_sample(
        x.reshape(b * g, c_in // g, h, w), grid, mode="bilinear", padding_mode="zeros", align_corners=False
    )  # (B*G, C/G, kh*Ho, kw*Wo)
    if mask is not None:
        m = mask.view(b, g, 1, kh, kw, ho, wo).permute(0, 1, 2, 5, 3, 6, 4)
        col = col.view(b, g, c_in // g, ho * kh, wo * kw) * m.reshape(b, g, 1, ho * kh, wo * kw)
    col = col.reshape(b, c_in, ho * kh, wo * kw)
    return F.conv2d(col, weight, bias, (kh, kw), 0, 1, groups)
