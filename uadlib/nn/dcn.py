"""Deformable convolution, v1 and modulated v2, in pure PyTorch (no compiled extension).

Definition (Dai et al. 2017, "Deformable Convolutional Networks", Eqs. 2-4; Zhu et al. 2019,
"Deformable ConvNets v2", Sec. 3.2, Eq. 1)::

    y(p) = sum_k  w_k * x(p0 + p_k + dp_k) * m_k

with p0 = (i * stride - padding) the top-left tap of output pixel p, p_k the dilated kernel
tap k (row-major over kh, kw), dp_k = (dy, dx) the learned offset and m_k in [0, 1] the modulation
(DCNv1: m_k = 1).  x(.) at fractional positions is bilinear interpolation with zeros outside the
input: each of the four neighbours that lies outside the image contributes zero, so a sample with
y <= -1, y >= H, x <= -1 or x >= W is zero (the ``torchvision.ops.deform_conv2d`` rule).

Tensor layout (identical to ``torchvision.ops.deform_conv2d``, so offsets and weights carry over):
offset (B, 2*G*kh*kw, H_out, W_out) with channel 2*(g*K + k) = dy and 2*(g*K + k) + 1 = dx for
offset group g and kernel tap k; mask (B, G*kh*kw, H_out, W_out), already passed through a
sigmoid by the caller; input channel c belongs to offset group c // (C_in / G).

Sampling strategies (``sampling=``; docs/dcn.md and docs/performance.md have the measurements that
chose them).  All build the sampled (im2col) values of every output pixel and finish with one GEMM
or convolution, so a FLOP counter sees exactly the FLOPs of the equivalent ``nn.Conv2d``:

* ``"gather"``: per sampling point, the flat rows of its four bilinear neighbours in a
  channels-last view of x and their four weights (mask folded in); one fused gather-and-blend,
  ``F.embedding_bag`` with per-sample weights, yields the im2col rows without materialising the
  four corners.  Without autograd (inference) it runs :func:`_conv_gather_inference`: a zero-padded
  table, exact offset splitting, and points ordered so that the im2col rows form an expanded image
  that one strided ``F.conv2d`` reduces (1.5-1.8x faster than the im2col path at 8 channels,
  1.0-1.2x at 16-64).  With autograd it runs :func:`_conv_gather` (im2col matrix, then a GEMM;
  embedding_bag's backward is slow).  Exports to ONNX as Gather ops.
* ``"grid_sample"``: ``F.grid_sample`` samples every (tap, offset group) plane, then the mask
  multiply and the GEMM.  Faster forward + backward; exports to ONNX ``GridSample`` (opset 16).
* ``"auto"`` (default): gather for inference (no gradient recorded), grid_sample while autograd
  records (unless there are >= 64 channels per offset group) and under ``torch.onnx.export``.

ONNX export (module attribute ``onnx_op``, switched for a whole model by :func:`onnx_export_op`):
``"GridSample"`` (default) traces the sampling strategy above (GridSample, opset >= 16);
``"DeformConv"`` emits the standard ONNX ``DeformConv`` operator (opset >= 19) through a custom op
whose ONNX symbolic is registered on first use (:func:`onnx_deform_conv2d`).  Both only act under
``torch.onnx.export``; eager results never depend on ``onnx_op``.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Iterator, Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

IntPair = int | Sequence[int]

_SAMPLINGS = ("auto", "gather", "grid_sample")
# Sampling points per gather chunk: 1 MB per-point float tensors (4 MB for the four corners), small
# enough to stay in cache and to be recycled by the allocator instead of faulting in fresh pages.
_CHUNK_POINTS = 1 << 18
# With at least this many channels per offset group the gather is also the faster training path.
_GATHER_TRAIN_CHANNELS = 64
# Sampling points per chunk of the inference path (docs/performance.md: best or tied of 2**13 ... 2**18).
_FAST_CHUNK_POINTS = 1 << 16
# dtypes of the inference path (half precision keeps the general gather: the inference path's exact
# row arithmetic would need a wider dtype than the input's).
_FAST_DTYPES = (torch.float32, torch.float64)
# What a deformable conv becomes in an ONNX graph, and the opset each needs.
ONNX_OPS = {"GridSample": 16, "DeformConv": 19}


def _pair(value: IntPair, name: str, minimum: int) -> tuple[int, int]:
    pair = (value, value) if isinstance(value, int) else tuple(value)
    if len(pair) != 2 or not all(isinstance(v, int) and v >= minimum for v in pair):
        raise ValueError(f"deform_conv2d: {name} must be an int or a pair of ints >= {minimum}, got {value!r}")
    return pair


def _out_hw(
    in_hw: tuple[int, int],
    kernel: tuple[int, int],
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
) -> tuple[int, int]:
    return tuple(  # type: ignore[return-value]
        (n + 2 * p - d * (k - 1) - 1) // s + 1 for n, k, s, p, d in zip(in_hw, kernel, stride, padding, dilation)
    )


def _check_shape(name: str, tensor: Tensor, expected: tuple[int, ...], why: str) -> None:
    if tuple(tensor.shape) != expected:
        raise ValueError(f"deform_conv2d: {name} must have shape {expected} ({why}), got {tuple(tensor.shape)}")


def _validate(
    x: Tensor,
    offset: Tensor,
    weight: Tensor,
    bias: Tensor | None,
    mask: Tensor | None,
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
) -> tuple[int, int, tuple[int, int]]:
    """Check every argument; return (groups, offset_groups, (H_out, W_out))."""
    if x.dim() != 4 or weight.dim() != 4:
        raise ValueError(
            f"deform_conv2d: x must be (B, C, H, W) and weight (C_out, C_in/groups, kh, kw), "
            f"got x {tuple(x.shape)} and weight {tuple(weight.shape)}"
        )
    b, c_in, h, w = x.shape
    c_out, c_per_group, kh, kw = weight.shape
    if c_per_group == 0 or c_in % c_per_group or c_out % (c_in // c_per_group):
        raise ValueError(
            f"deform_conv2d: x has {c_in} channels, weight expects {c_per_group} per group "
            f"and has {c_out} outputs; C_in must be a multiple of weight.shape[1] and C_out "
            f"of the group count"
        )
    groups = c_in // c_per_group
    out_hw = _out_hw((h, w), (kh, kw), stride, padding, dilation)
    if min(out_hw) < 1:
        raise ValueError(
            f"deform_conv2d: input {h}x{w} is too small for kernel {kh}x{kw} with padding "
            f"{padding} and dilation {dilation} (output would be {out_hw[0]}x{out_hw[1]})"
        )
    taps = kh * kw
    if offset.dim() != 4 or offset.shape[1] == 0 or offset.shape[1] % (2 * taps):
        raise ValueError(
            f"deform_conv2d: offset must be (B, 2*G*{kh}*{kw}, H_out, W_out) for a {kh}x{kw} "
            f"kernel, got {tuple(offset.shape)}"
        )
    offset_groups = offset.shape[1] // (2 * taps)
    if c_in % offset_groups:
        raise ValueError(
            f"deform_conv2d: {c_in} input channels are not divisible into {offset_groups} "
            f"offset groups (offset has {offset.shape[1]} channels)"
        )
    _check_shape("offset", offset, (b, 2 * offset_groups * taps, *out_hw), "B, 2*G*kh*kw, H_out, W_out")
    if mask is not None:
        _check_shape("mask", mask, (b, offset_groups * taps, *out_hw), "B, G*kh*kw, H_out, W_out")
    if bias is not None:
        _check_shape("bias", bias, (c_out,), "C_out")
    for name, t in (("offset", offset), ("weight", weight), ("mask", mask), ("bias", bias)):
        if t is not None and (t.dtype != x.dtype or t.device != x.device):
            raise ValueError(f"deform_conv2d: {name} is {t.dtype} on {t.device} but x is {x.dtype} on {x.device}")
    return groups, offset_groups, out_hw


def _base_grid(
    out_hw: tuple[int, int],
    kernel: tuple[int, int],
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
    like: Tensor,
) -> tuple[Tensor, Tensor]:
    """Undeformed sampling positions p0 + p_k, each (H_out, W_out, 1, K) (broadcast over groups)."""
    (ho, wo), (kh, kw) = out_hw, kernel
    dev, dt = like.device, like.dtype
    oy = torch.arange(ho, device=dev, dtype=dt) * stride[0] - padding[0]
    ox = torch.arange(wo, device=dev, dtype=dt) * stride[1] - padding[1]
    ky = (torch.arange(kh, device=dev, dtype=dt) * dilation[0]).repeat_interleave(kw)
    kx = (torch.arange(kw, device=dev, dtype=dt) * dilation[1]).repeat(kh)
    by = (oy.view(ho, 1, 1, 1) + ky.view(1, 1, 1, -1)).expand(ho, wo, 1, kh * kw)
    bx = (ox.view(1, wo, 1, 1) + kx.view(1, 1, 1, -1)).expand(ho, wo, 1, kh * kw)
    return by, bx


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

    Differences from :func:`_conv_gather`, each measured (docs/performance.md):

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


def _needs_grad(*tensors: Tensor | None) -> bool:
    return torch.is_grad_enabled() and any(t is not None and t.requires_grad for t in tensors)


def deform_conv2d(
    x: Tensor,
    offset: Tensor,
    weight: Tensor,
    bias: Tensor | None = None,
    stride: IntPair = 1,
    padding: IntPair = 0,
    dilation: IntPair = 1,
    mask: Tensor | None = None,
    *,
    sampling: str = "auto",
) -> Tensor:
    """Deformable convolution (DCNv2 when ``mask`` is given, DCNv1 otherwise).

    Args:
        x: input (B, C_in, H, W).
        offset: (B, 2*G*kh*kw, H_out, W_out), (dy, dx) per offset group and kernel tap; G is
            inferred from its channel count, as ``torchvision.ops.deform_conv2d`` does.
        weight: (C_out, C_in / groups, kh, kw); conv groups are inferred from C_in.
        bias: optional (C_out,).
        mask: optional modulation (B, G*kh*kw, H_out, W_out), already in [0, 1].
        sampling: "gather", "grid_sample" or "auto": gather when no gradient is needed (inference;
            float32/float64 inputs take the fast inference path), grid_sample when autograd records
            with fewer than 64 channels per offset group (its backward is then faster than the
            gather's) and while exporting to ONNX.  All give the same result.

    Returns:
        (B, C_out, H_out, W_out); the gather strategy returns it in channels-last memory format.
    """
    stride_, padding_ = _pair(stride, "stride", 1), _pair(padding, "padding", 0)
    dilation_ = _pair(dilation, "dilation", 1)
    groups, offset_groups, out_hw = _validate(x, offset, weight, bias, mask, stride_, padding_, dilation_)
    if sampling not in _SAMPLINGS:
        raise ValueError(f"deform_conv2d: sampling must be one of {_SAMPLINGS}, got {sampling!r}")
    exporting, grad = torch.onnx.is_in_onnx_export(), _needs_grad(x, offset, weight, bias, mask)
    if sampling == "auto":
        # Training: grid_sample's backward beats embedding_bag's below ~64 channels per offset group
        # (measured; docs/dcn.md); export: GridSample is the faster graph in onnxruntime.
        train = grad and x.shape[1] // offset_groups < _GATHER_TRAIN_CHANNELS
        sampling = "grid_sample" if exporting or train else "gather"
    if sampling == "gather" and not (grad or exporting) and x.shape[0] and x.dtype in _FAST_DTYPES:
        return _conv_gather_inference(
            x, offset, weight, bias, mask, stride_, padding_, dilation_, groups, offset_groups, out_hw
        )
    conv = _conv_grid_sample if sampling == "grid_sample" or x.shape[0] == 0 else _conv_gather
    out = conv(x, offset, weight, mask, stride_, padding_, dilation_, groups, offset_groups, out_hw)
    return out if bias is None else out + bias.view(1, -1, 1, 1)


def deform_conv2d_extra_flops(
    x_shape: Sequence[int], out_hw: Sequence[int], kernel_size: IntPair, offset_groups: int = 1, modulated: bool = True
) -> int:
    """FLOPs of the sampling and modulation that are not matmul/conv FLOPs.

    ``FlopCounterMode`` already counts the im2col GEMM, 2 * B * C_out * C_in/groups * K * H_out *
    W_out (the FLOPs of the equivalent ``nn.Conv2d``); add this for the rest.  Convention, the
    arithmetic of the bilinear formula, per sampling point (B * G * K * H_out * W_out): 2 adds for
    the position p0 + p_k + dp_k, 4 for the fractional parts and their complements, 4 multiplies
    for the corner weights and, when modulated, 2 multiplies folding the mask into the row factors;
    per sampled value (B * C_in * K * H_out * W_out): 4 multiplies and 3 adds for the bilinear
    blend.  Index arithmetic, floor and the edge handling are not counted (the counter does not
    count comparisons or elementwise ops anywhere else either).
    """
    kh, kw = _pair(kernel_size, "kernel_size", 1)
    batch, c_in = int(x_shape[0]), int(x_shape[1])
    locations = kh * kw * int(out_hw[0]) * int(out_hw[1])
    per_point = 2 + 4 + 4 + (2 if modulated else 0)
    return batch * offset_groups * locations * per_point + batch * c_in * locations * 7


@functools.cache
def _deform_conv_op():
    """``torch.ops.uadlib.onnx_deform_conv2d`` and its ONNX symbolic (``DeformConv``), registered once.

    The op computes :func:`deform_conv2d` (so tracing it gives correct values); the TorchScript
    exporter replaces it by one ``DeformConv`` node.  Registered lazily, on the first export that
    asks for it, so that importing uadlib registers nothing with torch.
    """
    from torch.onnx import symbolic_helper

    @torch.library.custom_op("uadlib::onnx_deform_conv2d", mutates_args=())
    def op(
        x: Tensor,
        weight: Tensor,
        offset: Tensor,
        mask: Tensor,
        bias: Tensor,
        stride: list[int],
        padding: list[int],
        dilation: list[int],
        groups: int,
        offset_groups: int,
    ) -> Tensor:
        return deform_conv2d(x, offset, weight, bias, stride, padding, dilation, mask).contiguous()

    @op.register_fake
    def _(x, weight, offset, mask, bias, stride, padding, dilation, groups, offset_groups):
        return x.new_empty(x.shape[0], weight.shape[0], offset.shape[2], offset.shape[3])

    @symbolic_helper.parse_args("v", "v", "v", "v", "v", "is", "is", "is", "i", "i")
    def symbolic(g, x, weight, offset, mask, bias, stride, padding, dilation, groups, offset_groups):
        # ONNX inputs (X, W, offset, B, mask); pads are (top, left, bottom, right).
        kernel = symbolic_helper._get_tensor_sizes(weight)[2:]
        return g.op(
            "DeformConv",
            x,
            weight,
            offset,
            bias,
            mask,
            dilations_i=dilation,
            group_i=groups,
            kernel_shape_i=kernel,
            offset_group_i=offset_groups,
            pads_i=padding + padding,
            strides_i=stride,
        )

    torch.onnx.register_custom_op_symbolic("uadlib::onnx_deform_conv2d", symbolic, ONNX_OPS["DeformConv"])
    return torch.ops.uadlib.onnx_deform_conv2d


def onnx_deform_conv2d(
    x: Tensor,
    offset: Tensor,
    weight: Tensor,
    bias: Tensor | None = None,
    stride: IntPair = 1,
    padding: IntPair = 0,
    dilation: IntPair = 1,
    mask: Tensor | None = None,
) -> Tensor:
    """:func:`deform_conv2d` as one op that exports to the standard ONNX ``DeformConv`` (opset >= 19).

    Same arguments and result as :func:`deform_conv2d` (no autograd: an export path); a missing
    mask is exported as ones (DCNv1), a missing bias as zeros.  The ONNX operator has the
    torchvision offset layout and boundary rule, so onnxruntime matches PyTorch (tests/nn/test_dcn.py).
    """
    stride_, padding_ = _pair(stride, "stride", 1), _pair(padding, "padding", 0)
    dilation_ = _pair(dilation, "dilation", 1)
    groups, offset_groups, out_hw = _validate(x, offset, weight, bias, mask, stride_, padding_, dilation_)
    taps = weight.shape[2] * weight.shape[3]
    if mask is None:
        mask = x.new_ones(x.shape[0], offset_groups * taps, *out_hw)
    if bias is None:
        bias = x.new_zeros(weight.shape[0])
    return _deform_conv_op()(
        x, weight, offset, mask, bias, list(stride_), list(padding_), list(dilation_), groups, offset_groups
    )


def deform_convs(model: nn.Module) -> list[_DeformConvNd]:
    """Every deformable conv module inside ``model``."""
    return [m for m in model.modules() if isinstance(m, _DeformConvNd)]


@contextlib.contextmanager
def onnx_export_op(model: nn.Module, op: str) -> Iterator[int]:
    """Within the block, every deformable conv of ``model`` exports as ``op`` ("GridSample" or "DeformConv").

    Yields the number of modules switched; restores their previous setting on exit.
    """
    if op not in ONNX_OPS:
        raise ValueError(f"onnx_export_op: op must be one of {tuple(ONNX_OPS)}, got {op!r}")
    mods = deform_convs(model)
    before = [m.onnx_op for m in mods]
    for m in mods:
        m.onnx_op = op
    try:
        yield len(mods)
    finally:
        for m, old in zip(mods, before):
            m.onnx_op = old


class _DeformConvNd(nn.Module):
    """Parameters, initialisation and checks shared by DeformConv2d and ModulatedDeformConv2d."""

    modulated = True

    def __init__(
        self,
        in_chs: int,
        out_chs: int,
        kernel_size: IntPair,
        stride: IntPair = 1,
        padding: IntPair = 0,
        dilation: IntPair = 1,
        groups: int = 1,
        offset_groups: int = 1,
        bias: bool = False,
        *,
        sampling: str = "auto",
    ) -> None:
        super().__init__()
        name = type(self).__name__
        for arg, value in (
            ("in_chs", in_chs),
            ("out_chs", out_chs),
            ("groups", groups),
            ("offset_groups", offset_groups),
        ):
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: {arg} must be a positive int, got {value!r}")
        if in_chs % groups or out_chs % groups:
            raise ValueError(f"{name}: in_chs={in_chs} and out_chs={out_chs} must be divisible by groups={groups}")
        if in_chs % offset_groups:
            raise ValueError(f"{name}: in_chs={in_chs} must be divisible by offset_groups={offset_groups}")
        if sampling not in _SAMPLINGS:
            raise ValueError(f"{name}: sampling must be one of {_SAMPLINGS}, got {sampling!r}")
        self.in_chs, self.out_chs, self.groups, self.offset_groups = in_chs, out_chs, groups, offset_groups
        self.kernel_size = _pair(kernel_size, "kernel_size", 1)
        self.stride = _pair(stride, "stride", 1)
        self.padding = _pair(padding, "padding", 0)
        self.dilation = _pair(dilation, "dilation", 1)
        self.sampling = sampling  # "grid_sample" for export; "auto" switches by itself under torch.onnx
        self.onnx_op = "GridSample"  # or "DeformConv" (opset >= 19); see onnx_export_op
        self.weight = nn.Parameter(torch.empty(out_chs, in_chs // groups, *self.kernel_size))
        self.bias = nn.Parameter(torch.empty(out_chs)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """The nn.Conv2d initialisation (Kaiming-uniform with a = sqrt(5), bias U(+-1/sqrt(fan_in)))."""
        nn.init.kaiming_uniform_(self.weight, a=math.sqrt(5))
        if self.bias is not None:
            fan_in = self.weight.shape[1] * self.kernel_size[0] * self.kernel_size[1]
            bound = 1 / math.sqrt(fan_in)
            nn.init.uniform_(self.bias, -bound, bound)

    def _run(self, x: Tensor, offset: Tensor, mask: Tensor | None) -> Tensor:
        taps = self.kernel_size[0] * self.kernel_size[1]
        if x.dim() == 4 and x.shape[1] != self.in_chs:
            raise ValueError(f"{type(self).__name__}: expected {self.in_chs} input channels, got x {tuple(x.shape)}")
        if offset.dim() == 4 and offset.shape[1] != 2 * self.offset_groups * taps:
            h_in, w_in = x.shape[-2:]
            ho, wo = _out_hw((h_in, w_in), self.kernel_size, self.stride, self.padding, self.dilation)
            raise ValueError(
                f"{type(self).__name__}: offset must have shape "
                f"{(x.shape[0], 2 * self.offset_groups * taps, ho, wo)} (offset_groups="
                f"{self.offset_groups}, kernel {self.kernel_size}), got {tuple(offset.shape)}"
            )
        if torch.onnx.is_in_onnx_export():
            return self._export(x, offset, mask)
        return deform_conv2d(
            x, offset, self.weight, self.bias, self.stride, self.padding, self.dilation, mask, sampling=self.sampling
        )

    def _export(self, x: Tensor, offset: Tensor, mask: Tensor | None) -> Tensor:
        """The traced form: float32 sampling (also in a half-precision graph), then ``onnx_op``."""
        if self.onnx_op not in ONNX_OPS:
            raise ValueError(f"{type(self).__name__}: onnx_op must be one of {tuple(ONNX_OPS)}, got {self.onnx_op!r}")
        dtype = x.dtype
        weight: Tensor = self.weight
        bias: Tensor | None = self.bias
        if dtype in (torch.float16, torch.bfloat16):  # sampling positions need float32 (docs/export.md)
            x, offset, weight = x.float(), offset.float(), weight.float()
            mask = None if mask is None else mask.float()
            bias = None if bias is None else bias.float()
        if self.onnx_op == "DeformConv":
            out = onnx_deform_conv2d(x, offset, weight, bias, self.stride, self.padding, self.dilation, mask)
        else:
            out = deform_conv2d(
                x, offset, weight, bias, self.stride, self.padding, self.dilation, mask, sampling=self.sampling
            )
        return out if out.dtype == dtype else out.to(dtype)

    def extra_flops(self, x_shape: Sequence[int], out_hw: Sequence[int]) -> int:
        """Non-matmul FLOPs of one forward pass (see :func:`deform_conv2d_extra_flops`)."""
        return deform_conv2d_extra_flops(x_shape, out_hw, self.kernel_size, self.offset_groups, self.modulated)

    def extra_repr(self) -> str:
        return (
            f"{self.in_chs}, {self.out_chs}, kernel_size={self.kernel_size}, stride={self.stride}, "
            f"padding={self.padding}, dilation={self.dilation}, groups={self.groups}, "
            f"offset_groups={self.offset_groups}, bias={self.bias is not None}, sampling={self.sampling!r}"
        )


class ModulatedDeformConv2d(_DeformConvNd):
    """Modulated deformable convolution, DCNv2 (Zhu et al. 2019, Sec. 3.2, Eq. 1).

    ``forward(x, offset, mask)``: (B, C_in, H, W) -> (B, C_out, H_out, W_out), with offset
    (B, 2*G*kh*kw, H_out, W_out) and mask (B, G*kh*kw, H_out, W_out) in the torchvision layout.
    The offset/mask predictor belongs to the wrapping block (usually a zero-initialised conv);
    ``weight`` has the shape and initialisation of the equivalent ``nn.Conv2d``.
    """

    def forward(self, x: Tensor, offset: Tensor, mask: Tensor) -> Tensor:
        return self._run(x, offset, mask)


class DeformConv2d(_DeformConvNd):
    """Deformable convolution, DCNv1 (Dai et al. 2017, Eq. 2): DCNv2 with every m_k = 1.

    ``forward(x, offset)``: (B, C_in, H, W) -> (B, C_out, H_out, W_out).
    """

    modulated = False

    def forward(self, x: Tensor, offset: Tensor) -> Tensor:
        return self._run(x, offset, None)
