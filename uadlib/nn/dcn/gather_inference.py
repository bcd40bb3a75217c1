"""The inference (no autograd) gather: samples laid out as an expanded image, then a strided conv.

A zero-padded table, exact offset splitting, and points ordered so that the im2col rows form an
expanded image that one strided ``F.conv2d`` reduces (1.5-1.8x faster than the im2col path at 8
channels, 1.0-1.2x at 16-64; docs/performance.md).  :func:`~uadlib.nn.dcn.functional.deform_conv2d`
takes it for ``sampling="gather"`` or ``"auto"`` when no gradient is recorded, outside ONNX export,
for float32/float64 inputs with at least one image.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from uadlib.nn.dcn.gather import _chunks

# Sampling points per chunk of the inference path (docs/performance.md: best or tied of 2**13 ... 2**18).
_FAST_CHUNK_POINTS = 1 << 16
# dtypes of the inference path (half precision keeps the general gather: the inference path's exact
# row arithmetic would need a wider dtype than the input's).
_FAST_DTYPES = (torch.float32, torch.float64)


def _inference_frame(
    out_hw: tuple[int, int],
    kernel: tuple[int, int],
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
    in_hw: tuple[int, int],
    steps: tuple[int, int],
    offset_groups: int,
    like: Tensor,
    index_dtype: torch.dtype,
) -> tuple[tuple[Tensor, Tensor], tuple[Tensor, Tensor], Tensor]:
    """Undeformed taps of the inference path, in the frame of a table padded by one pixel in front.

    Returns the bounds (lo_y, hi_y), shaped (H_out, kh, 1, 1, 1), and (lo_x, hi_x), shaped
    (W_out, kw, 1), that clamp an offset so that its sample's top-left neighbour lies in the padded
    table (padded coordinate in [0, size + 1]; farther out both neighbours are padding anyway), and
    the table row of every undeformed tap, (H_out, kh, W_out, kw, G), with row and column ``steps``.
    Everything is integer-valued, so clamping and splitting an offset stay exact.
    """
    (ho, wo), (kh, kw), (h, w) = out_hw, kernel, in_hw
    dev, dt = like.device, like.dtype
    base_y = (torch.arange(ho, device=dev, dtype=dt) * stride[0] + (1 - padding[0])).view(ho, 1, 1, 1, 1) + (
        torch.arange(kh, device=dev, dtype=dt) * dilation[0]
    ).view(1, kh, 1, 1, 1)
    base_x = (torch.arange(wo, device=dev, dtype=dt) * stride[1] + (1 - padding[1])).view(wo, 1, 1) + (
        torch.arange(kw, device=dev, dtype=dt) * dilation[1]
    ).view(1, kw, 1)
    groups = torch.arange(offset_groups, device=like.device, dtype=index_dtype)
    base_row = base_y.to(index_dtype) * steps[0] + (base_x.to(index_dtype) * steps[1] + groups)
    return (-base_y, (h + 1) - base_y), (-base_x, (w + 1) - base_x), base_row


def _inference_plan(batch: int, out_h: int, points_per_row: int, limit: int) -> list[tuple[int, int, int, int]]:
    """Chunks ``(b0, b1, r0, r1)`` of images and output rows, each of about ``limit`` sampling points."""
    return [(b0, b1, r0, r1) for b0, b1, bands in _chunks(batch, out_h, points_per_row, limit) for r0, r1 in bands]


def _corner_rows(top: Tensor, steps: tuple[int, int], last_row: int, index_dtype: torch.dtype) -> Tensor:
    """Table rows (..., 4) of the neighbours tl, tr, bl, br from the (float, integer-valued) top-left rows.

    Each corner is written straight into its slot: measured 1.1-1.2x faster than a broadcast add
    onto (..., 4) and 2.5x faster than filling (4, ...) and transposing (strided copies are slow).
    """
    top = top.to(index_dtype).clamp_(0, last_row)  # a NaN offset's row is arbitrary: clamp it to a valid one
    rows = torch.empty(*top.shape, 4, dtype=index_dtype, device=top.device)
    rows[..., 0] = top
    row_step, col_step = steps
    for corner, step in ((1, col_step), (2, row_step), (3, row_step + col_step)):
        torch.add(top, step, out=rows[..., corner])
    return rows


def _corner_weights(ty: Tensor, tx: Tensor, msk: Tensor | None) -> Tensor:
    """Bilinear weights (..., 4) of tl, tr, bl, br with the mask folded in; ``ty`` is overwritten.

    a = ty m and b = (1 - ty) m, then each corner is one product or difference written into its
    slot (measured: stacking onto a trailing axis of 4 is 3x slower, a broadcast outer product 13x).
    """
    a = ty if msk is None else ty.mul_(msk)
    b = (1 - a) if msk is None else msk - a
    wts = ty.new_empty(*ty.shape, 4)
    right = b * tx
    wts[..., 1] = right
    torch.sub(b, right, out=wts[..., 0])
    torch.mul(a, tx, out=right)
    wts[..., 3] = right
    torch.sub(a, right, out=wts[..., 2])
    return wts


def _conv_gather_inference(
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
    """Inference (no autograd) gather: samples laid out as an expanded image, then a strided conv.

    Differences from :func:`~uadlib.nn.dcn.gather._conv_gather`, each measured (docs/performance.md):

    * the table is x zero-padded by one pixel before and two after each axis, channels-last, so the
      bilinear corners need no validity factors: the offset is clamped (exactly, integer bounds)
      to keep the top-left neighbour inside the padded table and the padding supplies the zeros;
    * the offset is split exactly into integer and fraction before the tap position is added, so
      the fractions carry no rounding error of the (large) absolute coordinate;
    * sampling points are ordered (image, row, tap row, column, tap column, offset group), so the
      im2col rows of ``F.embedding_bag`` *are* a channels-last image of size (kh H_out, kw W_out)
      and the GEMM becomes ``F.conv2d`` with stride (kh, kw) (oneDNN's direct conv, faster than
      ``mm`` for few output channels; its FLOPs are those of the equivalent nn.Conv2d);
    * one copy of the offsets and of the mask per chunk, worked on in place; fewer tensor ops.

    Returns (B, C_out, H_out, W_out) in channels-last memory format.
    """
    b, c_in, h, w = x.shape
    c_out, _, kh, kw = weight.shape
    g_off, (ho, wo) = offset_groups, out_hw
    cg, hp, wp = c_in // g_off, h + 3, w + 3
    table = x.new_zeros(b, hp, wp, c_in)
    table[:, 1 : h + 1, 1 : w + 1] = x.permute(0, 2, 3, 1)
    table = table.view(-1, cg)  # row ((image * hp + y) * wp + x) * G + g, C/G wide
    steps, img_rows = (wp * g_off, g_off), hp * wp * g_off
    # Row arithmetic in floating point is exact below 2**24 (float32) or 2**53 (float64).
    rdt = x.dtype if x.dtype == torch.float64 or table.shape[0] < 2**24 else torch.float64
    idt = torch.int32 if table.shape[0] < 2**31 else torch.int64
    (lo_y, hi_y), (lo_x, hi_x), base_row = _inference_frame(
        out_hw, (kh, kw), stride, padding, dilation, (h, w), steps, g_off, x, rdt
    )
    # (B, G*K*2, Ho, Wo) -> (2, B, Ho, kh, Wo, kw, G); mask -> (B, Ho, kh, Wo, kw, G): views only.
    off_all = offset.view(b, g_off, kh, kw, 2, ho, wo).permute(4, 0, 5, 2, 6, 3, 1)
    msk_all = None if mask is None else mask.view(b, g_off, kh, kw, ho, wo).permute(0, 4, 2, 5, 3, 1)
    plan = _inference_plan(b, ho, kh * wo * kw * g_off, _FAST_CHUNK_POINTS)
    out: Tensor | None = None
    for b0, b1, r0, r1 in plan:
        n = b1 - b0
        ty, tx = off_all[:, b0:b1, r0:r1].clone(memory_format=torch.contiguous_format)
        fy = ty.clamp_(lo_y[r0:r1], hi_y[r0:r1]).floor()
        fx = tx.clamp_(lo_x, hi_x).floor()
        ty.sub_(fy), tx.sub_(fx)
        # One image per chunk reads its own slice of the table; several carry an image offset.
        top = (
            base_row[r0:r1]
            if n == 1
            else base_row[r0:r1] + (torch.arange(n, device=x.device, dtype=rdt).view(n, 1, 1, 1, 1, 1) * img_rows)
        )
        top = torch.add(top, fy.to(rdt), alpha=steps[0]).add_(fx.to(rdt), alpha=steps[1])
        part = table[b0 * img_rows : b1 * img_rows]
        rows = _corner_rows(top, steps, part.shape[0] - 1 - sum(steps), idt)
        msk = None if msk_all is None else msk_all[b0:b1, r0:r1].clone(memory_format=torch.contiguous_format)
        wts = _corner_weights(ty, tx, msk)
        col = F.embedding_bag(rows.view(-1, 4), part, per_sample_weights=wts.view(-1, 4), mode="sum")
        col = col.view(n, (r1 - r0) * kh, wo * kw, c_in).permute(0, 3, 1, 2)  # channels-last view
        piece = F.conv2d(col, weight, bias, (kh, kw), 0, 1, groups)
        if len(plan) == 1:
            return piece
        if out is None:
            out = x.new_empty(b, ho, wo, c_out)
        out[b0:b1, r0:r1] = piece.permute(0, 2, 3, 1)
    if out is None:  # the plan is never empty (B >= 1 images, H_out >= 1 rows)
        raise RuntimeError(f"deform_conv2d: empty inference plan for x {tuple(x.shape)}")
    return out.permute(0, 3, 1, 2)
