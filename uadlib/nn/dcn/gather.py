"""The differentiable gather strategy: im2col rows by one fused gather-and-blend, then one GEMM.

Per sampling point, the flat rows of its four bilinear neighbours in a channels-last view of x and
their four weights (mask folded in); ``F.embedding_bag`` with per-sample weights yields the im2col
rows without materialising the four corners.  It runs for ``sampling="gather"`` where the inference
path does not (autograd records, half precision, ONNX export, which traces it as Gather ops) and for
``sampling="auto"`` while autograd records with >= 64 channels per offset group.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from uadlib.nn.dcn.geometry import _base_grid

# Sampling points per gather chunk: 1 MB per-point float tensors (4 MB for the four corners), small
# enough to stay in cache and to be recycled by the allocator instead of faulting in fresh pages.
_CHUNK_POINTS = 1 << 18


def _axis_factors(coord: Tensor, size: int) -> tuple[Tensor, Tensor, Tensor]:
    """Bilinear factors along one axis, in a frame whose two pixels always lie inside the image.

    Returns ``first`` = clamp(floor(coord), 0, size - 2) (float, no grad) and the weights w0, w1 of
    pixels ``first`` and ``first + 1``.  With coord clamped to [-1, size] and t = coord - first in
    [-1, 2]:

    * t in [0, 1): (1 - t, t), the interior;
    * t in [-1, 0): (1 + t, 0), coord in [-1, 0): only pixel 0 is inside;
    * t in [1, 2]: (0, 2 - t), coord in [size - 1, size]: only the last pixel is inside;
    * coord <= -1 or >= size: (0, 0), the sample is entirely outside.

    Neighbours outside the image never get an index, so no padded copy of the input is needed and
    every gathered index is valid.  Written with relu (whose derivative at 0 is 0) as
    w0 = relu(1 - t) - 2 relu(-t) and w1 = 2 - t + relu(-t) - 2 relu(1 - t), the derivatives at
    integer coordinates are the one-sided ones of the usual floor-based formula (as torchvision);
    zero-initialised offsets sit exactly there.  (torch.where would do the same, ~20x slower.)
    """
    coord = coord.clamp(-1, size)  # farther out is entirely outside: zero value, zero gradient
    with torch.no_grad():
        first = coord.floor().clamp_(0, max(size - 2, 0)).nan_to_num_(0.0)  # NaN offsets: any valid index
    t = coord - first
    right, left = (1 - t).relu(), (-t).relu()
    w0 = torch.sub(right, left, alpha=2)
    w1 = torch.sub((2 - t) + left, right, alpha=2) if size > 1 else torch.zeros_like(t)
    return first, w0, w1


def _corners(
    off: Tensor, msk: Tensor | None, by: Tensor, bx: Tensor, in_hw: tuple[int, int], scale: int, shift: Tensor
) -> tuple[Tensor, Tensor]:
    """Table rows and weights of the four bilinear neighbours of every sampling point.

    ``off`` is (n, rows, W_out, G, K, 2) and ``msk`` (n, rows, W_out, G, K) or None; the results
    are (n, rows, W_out, G, K, 4).  The row of input pixel (iy, ix) is ``(iy * W + ix) * scale +
    shift``.  The mask is folded into the row factors (2 multiplies per point rather than one per
    sampled channel).
    """
    h, w = in_hw
    fy, wy0, wy1 = _axis_factors(off[..., 0] + by, h)
    fx, wx0, wx1 = _axis_factors(off[..., 1] + bx, w)
    if msk is not None:
        wy0, wy1 = wy0 * msk, wy1 * msk
    # Filled corner by corner: ~3x faster than torch.stack(..., -1) for float, and autograd-safe.
    weights = wy0.new_empty(*wy0.shape, 4)
    for corner, (fac_y, fac_x) in enumerate(((wy0, wx0), (wy0, wx1), (wy1, wx0), (wy1, wx1))):
        weights[..., corner] = fac_y * fac_x
    with torch.no_grad():
        top = fy.to(shift.dtype).mul_(w * scale).add_(fx.to(shift.dtype), alpha=scale).add_(shift)
        dx, dy = scale * min(w - 1, 1), scale * w * min(h - 1, 1)  # 0 along an axis of size 1
        rows = torch.stack((top, top + dx, top + dy, top + (dx + dy)), -1)
    return rows, weights


def _chunks(batch: int, out_h: int, points_per_row: int, limit: int) -> list[tuple[int, int, list[tuple[int, int]]]]:
    """Split (images, output rows) into pieces of at most about ``limit`` sampling points.

    Returns ``(b0, b1, [(r0, r1), ...])``: whole images grouped while they are small, row bands
    of a single image when one image is large.
    """
    per_image = out_h * points_per_row
    if per_image > limit:
        band = max(1, limit // points_per_row)
        bands = [(r, min(r + band, out_h)) for r in range(0, out_h, band)]
        return [(b, b + 1, bands) for b in range(batch)]
    step = max(1, limit // per_image)
    return [(b, min(b + step, batch), [(0, out_h)]) for b in range(0, batch, step)]


def _conv_gather(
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
    """Gather strategy: im2col rows by one fused gather-and-blend, then one GEMM.

    The table is x in channels-last rows, row (image i, pixel, offset group g) = x[i, group g, pixel]
    (C_in/G wide); ``F.embedding_bag`` with the four corner weights as per-sample weights returns
    the im2col row of every sampling point without materialising the four gathered corners.
    Returns (B, C_out, H_out, W_out) in channels-last memory format.
    """
    b, c_in, h, w = x.shape
    c_out, _, kh, kw = weight.shape
    taps, g_off, (ho, wo) = kh * kw, offset_groups, out_hw
    cg, dev = c_in // g_off, x.device
    w_col = _col_weight(weight, groups, g_off, taps)
    by, bx = _base_grid(out_hw, (kh, kw), stride, padding, dilation, offset)
    # (B, G*K*2, Ho, Wo) -> (B, Ho, Wo, G, K, 2), mask -> (B, Ho, Wo, G, K): one transpose each.
    off_all = offset.permute(0, 2, 3, 1).reshape(b, ho, wo, g_off, taps, 2)
    msk_all = None if mask is None else mask.permute(0, 2, 3, 1).reshape(b, ho, wo, g_off, taps)
    exporting = torch.onnx.is_in_onnx_export()
    pieces = []
    # One chunk while exporting: the loop would be unrolled into the graph.
    for b0, b1, bands in _chunks(b, ho, wo * g_off * taps, 2**62 if exporting else _CHUNK_POINTS):
        n = b1 - b0
        # (n*H*W*G, C/G) rows; no copy when x is already channels-last
        table = x[b0:b1].permute(0, 2, 3, 1).contiguous().view(-1, cg)
        idt = torch.int32 if table.shape[0] < 2**31 else torch.int64
        shift = torch.arange(n, device=dev, dtype=idt).view(n, 1, 1, 1, 1) * (h * w * g_off) + torch.arange(
            g_off, device=dev, dtype=idt
        ).view(g_off, 1)
        for r0, r1 in bands:
            msk = None if msk_all is None else msk_all[b0:b1, r0:r1]
            rows, wts = _corners(off_all[b0:b1, r0:r1], msk, by[r0:r1], bx[r0:r1], (h, w), g_off, shift)
            rows, wts = rows.view(-1, 4), wts.view(-1, 4)
            if exporting:  # embedding_bag has no plain ONNX form; Gather per corner, then blend
                col = F.embedding(rows[:, 0], table) * wts[:, 0:1]
                for j in range(1, 4):
                    col = col + F.embedding(rows[:, j], table) * wts[:, j : j + 1]
            else:
                col = F.embedding_bag(rows, table, per_sample_weights=wts, mode="sum")
            pieces.append(_col_matmul(col.view(-1, g_off, taps, cg), w_col, groups).view(-1, wo, c_out))
    out = pieces[0] if len(pieces) == 1 else torch.cat(pieces, 0)
    return out.view(b, ho, wo, c_out).permute(0, 3, 1, 2)


def _col_weight(weight: Tensor, groups: int, offset_groups: int, taps: int) -> Tensor:
    """Weight as the GEMM right-hand side of the im2col matrix (rows ordered (G, K, C/G) for one group)."""
    c_out, cpg = weight.shape[:2]
    if groups == 1:
        return weight.view(c_out, offset_groups, cpg // offset_groups, taps).permute(1, 3, 2, 0).reshape(-1, c_out)
    return weight.view(groups, c_out // groups, cpg, taps).permute(0, 3, 2, 1).reshape(groups, taps * cpg, -1)


def _col_matmul(col: Tensor, w_col: Tensor, groups: int) -> Tensor:
    """(M, G, K, C/G) im2col rows times the weight -> (M, C_out)."""
    m, g_off, taps, cg = col.shape
    if groups == 1:
        return col.reshape(m, -1).mm(w_col)
    # Conv groups split the channel axis; regroup the columns as (groups, M, K * C_in/groups).
    col = col.transpose(1, 2).reshape(m, taps, groups, -1).permute(2, 0, 1, 3).reshape(groups, m, -1)
    return torch.bmm(col, w_col).transpose(0, 1).reshape(m, -1)
