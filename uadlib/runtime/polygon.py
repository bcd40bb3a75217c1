"""Exact IoU of oriented boxes in numpy, vectorised over box pairs.

The intersection of two convex quadrilaterals is the convex polygon spanned by the corners of
each box that lie inside the other and the crossing points of their edges. Every pair has at
most 4 + 4 + 16 such candidate points: they are computed for all pairs at once, the invalid ones
masked, the valid ones sorted by angle around their mean and their shoelace area summed (the
masked slots repeat the first point, adding zero). Duplicated points (identical or touching boxes)
add zero area too, so identical boxes give IoU 1 and boxes touching along a side give 0.

Pairs are computed relative to their midpoint, in float64, and only for pairs whose circumscribed
circles overlap (the others have IoU 0). Widths and heights are taken by magnitude; zero-size
boxes have IoU 0 with everything. The torch twin is :func:`uadlib.ops.pairwise_polygon_iou`.
"""

from __future__ import annotations

import numpy as np

from uadlib.core.boxes import xywhr2corners

EPS = 1e-7
_T_TOL = 1e-9  # edge parameters this far outside [0, 1] still count as a crossing


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _inside(points: np.ndarray, quads: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """(P, K, 2) points inside the (P, 4, 2) CCW quads (within ``tol`` (P,)) -> (P, K) bool."""
    edges = np.roll(quads, -1, axis=1) - quads  # (P, 4, 2)
    rel = points[:, :, None, :] - quads[:, None, :, :]  # (P, K, 4, 2)
    side = _cross(edges[:, None], rel) / np.maximum(np.linalg.norm(edges, axis=-1), 1e-300)[:, None]
    return (side >= -tol[:, None, None]).all(-1)


def _edge_crossings(q1: np.ndarray, q2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Crossing points of the 4 x 4 edge pairs: (P, 16, 2) points and (P, 16) validity."""
    p, r = q1[:, :, None, :], (np.roll(q1, -1, axis=1) - q1)[:, :, None, :]  # (P, 4, 1, 2)
    q, s = q2[:, None, :, :], (np.roll(q2, -1, axis=1) - q2)[:, None, :, :]  # (P, 1, 4, 2)
    denom = _cross(r, s)  # (P, 4, 4)
    qp = q - p
    parallel = np.abs(denom) <= 1e-12 * np.linalg.norm(r, axis=-1) * np.linalg.norm(s, axis=-1)
    safe = np.where(parallel, 1.0, denom)
    t, u = _cross(qp, s) / safe, _cross(qp, r) / safe
    ok = ~parallel & (t >= -_T_TOL) & (t <= 1 + _T_TOL) & (u >= -_T_TOL) & (u <= 1 + _T_TOL)
    points = p + t[..., None] * r
    return points.reshape(len(q1), 16, 2), ok.reshape(len(q1), 16)


def _convex_area(points: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Area of the convex hull of the valid points of each row, (P, K, 2) and (P, K) -> (P,)."""
    count = valid.sum(1)
    mean = (points * valid[..., None]).sum(1) / np.maximum(count, 1)[:, None]
    rel = points - mean[:, None, :]
    angle = np.where(valid, np.arctan2(rel[..., 1], rel[..., 0]), np.inf)
    order = np.argsort(angle, axis=1, kind="stable")
    pts = np.take_along_axis(rel, order[..., None], axis=1)
    ok = np.take_along_axis(valid, order, axis=1)
    pts = np.where(ok[..., None], pts, pts[:, :1])  # masked slots repeat the first point
    area = 0.5 * _cross(pts, np.roll(pts, -1, axis=1)).sum(1)
    return np.where(count >= 3, np.abs(area), 0.0)


def _intersection(b1: np.ndarray, b2: np.ndarray) -> np.ndarray:
    """Intersection areas of (P, 5) x (P, 5) float64 box pairs with non-negative sizes."""
    origin = (b1[:, :2] + b2[:, :2]) / 2
    shift = np.concatenate((origin, np.zeros((len(origin), 3))), 1)
    q1, q2 = xywhr2corners(b1 - shift, np.float64), xywhr2corners(b2 - shift, np.float64)
    tol = 1e-9 * np.maximum(b1[:, 2:4].max(1), b2[:, 2:4].max(1))
    cross_pts, cross_ok = _edge_crossings(q1, q2)
    points = np.concatenate((q1, q2, cross_pts), 1)
    valid = np.concatenate((_inside(q1, q2, tol), _inside(q2, q1, tol), cross_ok), 1)
    return _convex_area(points, valid)


def _abs_size(boxes) -> np.ndarray:
    b = np.asarray(boxes, np.float64).reshape(-1, 5).copy()
    b[:, 2:4] = np.abs(b[:, 2:4])
    return b


def pairwise_polygon_iou(boxes1: np.ndarray, boxes2: np.ndarray, max_pairs: int = 1 << 14) -> np.ndarray:
    """Exact IoU of every pair of oriented xywhr boxes: (N, 5) x (M, 5) -> (N, M), in float32.

    Pairs are clipped in batches of at most ``max_pairs`` so memory stays bounded.
    """
    b1, b2 = _abs_size(boxes1), _abs_size(boxes2)
    out = np.zeros((len(b1), len(b2)), np.float64)
    if out.size == 0:
        return out.astype(np.float32)
    radius1, radius2 = np.hypot(b1[:, 2], b1[:, 3]) / 2, np.hypot(b2[:, 2], b2[:, 3]) / 2
    dist2 = np.square(b1[:, None, 0] - b2[None, :, 0]) + np.square(b1[:, None, 1] - b2[None, :, 1])
    reach = (radius1[:, None] + radius2[None, :]) * (1 + 1e-4) + 1e-4
    with np.errstate(invalid="ignore"):
        ii, jj = np.nonzero(dist2 <= np.square(reach))
    area1, area2 = b1[:, 2] * b1[:, 3], b2[:, 2] * b2[:, 3]
    for start in range(0, len(ii), max_pairs):  # batches of pairs, not a loop over boxes
        i, j = ii[start : start + max_pairs], jj[start : start + max_pairs]
        with np.errstate(invalid="ignore", divide="ignore"):
            inter = np.minimum(np.maximum(_intersection(b1[i], b2[j]), 0), np.minimum(area1[i], area2[j]))
            out[i, j] = inter / (area1[i] + area2[j] - inter + EPS)
    return out.astype(np.float32)


def polygon_iou(boxes1: np.ndarray, boxes2: np.ndarray) -> np.ndarray:
    """Exact IoU of oriented boxes row by row: (N, 5) x (N, 5) -> (N,)."""
    b1, b2 = _abs_size(boxes1), _abs_size(boxes2)
    if len(b1) != len(b2):
        raise ValueError(f"polygon_iou: {len(b1)} and {len(b2)} boxes; pass equal counts (or use the pairwise form)")
    with np.errstate(invalid="ignore", divide="ignore"):
        inter = np.minimum(np.maximum(_intersection(b1, b2), 0), np.minimum(b1[:, 2] * b1[:, 3], b2[:, 2] * b2[:, 3]))
        return (inter / (b1[:, 2] * b1[:, 3] + b2[:, 2] * b2[:, 3] - inter + EPS)).astype(np.float32)
