"""Exact IoU of oriented boxes by convex clipping, vectorised over box pairs.

The intersection of two convex quadrilaterals A and B is bounded by the parts of A's edges that
lie inside B and the parts of B's edges that lie inside A. By Green's theorem its area is the sum,
over those boundary pieces s->e, of cross(s, e) / 2 (the shoelace formula, which needs no vertex
ordering when written per directed segment). Each edge is clipped to the other box with the
Cyrus-Beck parametric test against its four half-planes. For every pair this is a fixed amount
of work on (pairs, 8 edges, 4 half-planes) tensors: no variable vertex counts, no sorting, no
compaction (a Sutherland-Hodgman clip of the polygon gives the same area with several times the
tensor traffic).

Numerics:
- both boxes of a pair are expressed relative to the midpoint of their centres, so large pixel
  coordinates do not eat the float32 mantissa;
- a point counts as inside a half-plane when its signed distance is above ``-tol`` (``tol`` is a
  small fraction of the box size: 2e-6 in float32, 1e-10 in float64);
- coincident edges (an edge of A within a few ``tol`` of an edge line of B, as in identical or
  touching boxes) are classified once and both passes follow that decision: A's copy is counted
  and B's copy only when the two run in opposite directions (then the two pieces cancel: boxes
  touching along a side intersect in zero area; identical boxes give IoU 1). Deciding this twice,
  once per box, would let rounding count a shared edge on both sides or on neither;
- the intersection is clamped to ``[0, min(area)]``, so zero-size boxes give IoU 0 and no input
  of finite values gives NaN. Negative widths or heights are treated by magnitude.

Unlike ProbIoU (:mod:`uadlib.ops.obb`), which compares Gaussian approximations of the boxes, this
is the exact area ratio ``|A ∩ B| / |A ∪ B|``.
"""

from __future__ import annotations

import torch

from uadlib.ops.obb import xywhr2corners


def _check(boxes: torch.Tensor, name: str) -> None:
    if not isinstance(boxes, torch.Tensor):
        raise TypeError(f"{name} must be a torch.Tensor of xywhr boxes, got {type(boxes).__name__}")
    if boxes.shape[-1:] != (5,):
        raise ValueError(f"{name} must have shape (..., 5) (cx, cy, w, h, angle), got {tuple(boxes.shape)}")


def _side_distances(starts: torch.Tensor, ends: torch.Tensor, quads: torch.Tensor):
    """cross(dir_k, p - anchor_k) of edge ends (P, E, 2) to the 4 half-planes of quads (P, 4, 2).

    Returns (P, E, 4) values for the starts and the ends (signed distance times |dir_k|, positive
    inside a CCW quad) and the quads' edge directions (P, 4, 2).
    """
    dirs = quads.roll(-1, dims=1) - quads
    px, py = dirs[..., 0][:, None, :], dirs[..., 1][:, None, :]
    offset = (dirs[..., 0] * quads[..., 1] - dirs[..., 1] * quads[..., 0])[:, None, :]
    d_s = px * starts[..., 1:2] - py * starts[..., 0:1] - offset
    d_e = px * ends[..., 1:2] - py * ends[..., 0:1] - offset
    return d_s, d_e, dirs


def _inside_piece_area(starts, ends, d_s, d_e, in_s, in_e) -> torch.Tensor:
    """Sum of cross(s, e) / 2 over the parts of the edges (P, E, 2) inside all 4 half-planes.

    Cyrus-Beck: each half-plane an edge crosses bounds its parameter range from below (entering)
    or above (leaving); the denominators are non-zero wherever a crossing is used.
    """
    crossing = in_s != in_e
    t_cross = (d_s / torch.where(crossing, d_s - d_e, torch.ones_like(d_s))).clamp(0, 1)
    t0 = torch.where(~in_s & in_e, t_cross, torch.zeros_like(d_s)).amax(-1)
    t1 = torch.where(in_s & ~in_e, t_cross, torch.ones_like(d_s)).amin(-1)
    length = (t1 - t0).clamp(min=0)
    length = torch.where((~in_s & ~in_e).any(-1), torch.zeros_like(length), length)
    # cross(s + t0 (e - s), s + t1 (e - s)) = (t1 - t0) cross(s, e)
    return (length * (starts[..., 0] * ends[..., 1] - starts[..., 1] * ends[..., 0])).sum(-1) / 2


def _intersection_flat(b1: torch.Tensor, b2: torch.Tensor) -> torch.Tensor:
    """Intersection areas of (P, 5) x (P, 5) box pairs (w, h already non-negative)."""
    origin = (b1[:, :2] + b2[:, :2]) / 2
    shift = torch.cat((origin, origin.new_zeros(origin.shape[0], 3)), 1)
    c1 = xywhr2corners(b1 - shift)  # (P, 4, 2), CCW in a y-up frame for w, h >= 0
    c2 = xywhr2corners(b2 - shift)
    e1, e2 = c1.roll(-1, dims=1), c2.roll(-1, dims=1)
    size = torch.maximum(b1[:, 2:4].amax(1), b2[:, 2:4].amax(1))
    rel_eps = 2e-6 if b1.dtype == torch.float32 else 1e-10
    d1s, d1e, dir2 = _side_distances(c1, e1, c2)  # [i, k]: edge i of box 1 vs half-plane k of box 2
    d2s, d2e, dir1 = _side_distances(c2, e2, c1)  # [k, i]: edge k of box 2 vs half-plane i of box 1
    tol2 = (rel_eps * size[:, None] * dir2.norm(dim=-1))[:, None, :]  # distance tolerance * |dir|
    tol1 = (rel_eps * size[:, None] * dir1.norm(dim=-1))[:, None, :]
    # Coincident edges are classified once, from box 1's side, with a wider band than the inside
    # test; both passes then follow that one decision, so noise can never count such an edge on
    # both sides or on neither (outside the band the two tests are far from their thresholds).
    coincident = (d1s.abs() <= 4 * tol2) & (d1e.abs() <= 4 * tol2)
    opposite = (dir1[:, :, None, :] * dir2[:, None, :, :]).sum(-1) < 0
    in1s, in1e = (d1s >= -tol2) | coincident, (d1e >= -tol2) | coincident
    coincident_t, opposite_t = coincident.transpose(1, 2), opposite.transpose(1, 2)
    in2s = torch.where(coincident_t, opposite_t, d2s >= -tol1)
    in2e = torch.where(coincident_t, opposite_t, d2e >= -tol1)
    return _inside_piece_area(c1, e1, d1s, d1e, in1s, in1e) + _inside_piece_area(c2, e2, d2s, d2e, in2s, in2e)


def obb_intersection_area(boxes1: torch.Tensor, boxes2: torch.Tensor) -> torch.Tensor:
    """Element-wise exact intersection area of oriented boxes, (..., 5) x (..., 5) -> (...).

    The inputs broadcast against each other.
    """
    _check(boxes1, "boxes1")
    _check(boxes2, "boxes2")
    boxes1, boxes2 = torch.broadcast_tensors(boxes1, boxes2)
    shape = boxes1.shape[:-1]
    b1 = _abs_size(boxes1.reshape(-1, 5))
    b2 = _abs_size(boxes2.reshape(-1, 5))
    if b1.shape[0] == 0:
        return b1.new_zeros(shape)
    area1, area2 = b1[:, 2] * b1[:, 3], b2[:, 2] * b2[:, 3]
    inter = _intersection_flat(b1, b2)
    # clamp away the tolerance's excess; zero-size boxes intersect nothing
    inter = torch.minimum(inter.clamp(min=0), torch.minimum(area1, area2))
    return inter.reshape(shape)


def _abs_size(boxes: torch.Tensor) -> torch.Tensor:
    if not boxes.is_floating_point() or boxes.dtype in (torch.float16, torch.bfloat16):
        boxes = boxes.float()  # half precision cannot resolve the tolerances used here
    return torch.cat((boxes[:, :2], boxes[:, 2:4].abs(), boxes[:, 4:5]), 1)


def polygon_iou(boxes1: torch.Tensor, boxes2: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """Element-wise exact IoU of oriented ``xywhr`` boxes, (..., 5) x (..., 5) -> (...)."""
    inter = obb_intersection_area(boxes1, boxes2)
    area1 = (boxes1[..., 2] * boxes1[..., 3]).abs()
    area2 = (boxes2[..., 2] * boxes2[..., 3]).abs()
    return inter / (area1 + area2 - inter + eps)


def pairwise_polygon_iou(
    boxes1: torch.Tensor, boxes2: torch.Tensor, eps: float = 1e-7, max_pairs: int = 1 << 16
) -> torch.Tensor:
    """Exact IoU of every pair of oriented boxes: (N, 5) x (M, 5) -> (N, M).

    Only pairs whose circumscribed circles overlap are clipped (the others have IoU 0), in batches
    of at most ``max_pairs`` pairs so that memory stays bounded for large N x M.
    """
    _check(boxes1, "boxes1")
    _check(boxes2, "boxes2")
    if boxes1.ndim != 2 or boxes2.ndim != 2:
        raise ValueError(
            f"pairwise_polygon_iou expects (N, 5) and (M, 5), got {tuple(boxes1.shape)} and {tuple(boxes2.shape)}"
        )
    dtype = torch.promote_types(boxes1.dtype, boxes2.dtype)
    b1, b2 = _abs_size(boxes1.to(dtype)), _abs_size(boxes2.to(dtype))
    out = b1.new_zeros(b1.shape[0], b2.shape[0])
    if out.numel() == 0:
        return out
    radius1 = b1[:, 2:4].norm(dim=1) / 2
    radius2 = b2[:, 2:4].norm(dim=1) / 2
    # explicit differences (cdist's matrix-product shortcut loses precision at large coordinates);
    # a generous slack only costs a few extra clips
    dist2 = (b1[:, None, 0] - b2[None, :, 0]).square() + (b1[:, None, 1] - b2[None, :, 1]).square()
    reach = (radius1[:, None] + radius2[None, :]) * (1 + 1e-4) + 1e-4
    close = dist2 <= reach.square()
    ii, jj = close.nonzero(as_tuple=True)
    area1, area2 = b1[:, 2] * b1[:, 3], b2[:, 2] * b2[:, 3]
    for start in range(0, ii.numel(), max_pairs):  # batches of pairs bound the memory
        i, j = ii[start : start + max_pairs], jj[start : start + max_pairs]
        inter = _intersection_flat(b1[i], b2[j])
        inter = torch.minimum(inter.clamp(min=0), torch.minimum(area1[i], area2[j]))
        out[i, j] = inter / (area1[i] + area2[j] - inter + eps)
    return out
