"""Box conversions shared by both halves: numpy arrays (and, for the axis-aligned ones, torch tensors).

Naming follows the YOLO ecosystem: ``xywh2xyxy`` converts centre-size boxes to corner boxes.
Oriented boxes are ``xywhr``: centre, width, height and angle ``r`` in radians, with corners
``c ± w/2 (cos r, sin r) ± h/2 (-sin r, cos r)`` in image coordinates (x right, y down), the
order ``(+w+h, -w+h, -w-h, +w-h)`` — the same formula as the differentiable torch twin
:func:`uadlib.ops.obb.xywhr2corners` that the losses use. Canonical labels keep ``r`` in
``[0, pi/2)``: ``(w, h, r)`` equals ``(h, w, r + pi/2)`` and ``(w, h, r + pi)``.

Nothing here imports torch: the axis-aligned conversions only index and do arithmetic, so they
accept any array type with numpy-style indexing and a ``copy``/``clone`` method.
"""

from __future__ import annotations

import numpy as np

HALF_PI = np.pi / 2


def _as_boxes(x):
    """``x`` as an array type with numpy indexing (torch tensors pass through), and a float copy to write."""
    if hasattr(x, "clone"):
        return x, x.clone()
    x = np.asarray(x)
    return x, x.astype(np.result_type(x, np.float32), copy=True)


def xywh2xyxy(x):
    """(..., 4) centre-size boxes -> corner boxes (numpy arrays or torch tensors)."""
    x, y = _as_boxes(x)
    half_w, half_h = x[..., 2] / 2, x[..., 3] / 2
    y[..., 0] = x[..., 0] - half_w
    y[..., 1] = x[..., 1] - half_h
    y[..., 2] = x[..., 0] + half_w
    y[..., 3] = x[..., 1] + half_h
    return y


def xyxy2xywh(x):
    """(..., 4) corner boxes -> centre-size boxes (numpy arrays or torch tensors)."""
    x, y = _as_boxes(x)
    y[..., 0] = (x[..., 0] + x[..., 2]) / 2
    y[..., 1] = (x[..., 1] + x[..., 3]) / 2
    y[..., 2] = x[..., 2] - x[..., 0]
    y[..., 3] = x[..., 3] - x[..., 1]
    return y


def xyxy2corners(xyxy: np.ndarray) -> np.ndarray:
    """(n, 4) x1 y1 x2 y2 -> (n, 4, 2) float32 corners (tl, tr, br, bl)."""
    xyxy = np.asarray(xyxy)
    x1, y1, x2, y2 = (xyxy[:, i] for i in range(4))
    return np.stack(
        (np.stack((x1, y1), -1), np.stack((x2, y1), -1), np.stack((x2, y2), -1), np.stack((x1, y2), -1)),
        axis=1,
    ).astype(np.float32)


def corners2xyxy(corners: np.ndarray) -> np.ndarray:
    """(n, k, 2) corners -> (n, 4) axis-aligned hull x1 y1 x2 y2."""
    return np.concatenate((corners.min(axis=1), corners.max(axis=1)), axis=1)


def xywhr2corners(xywhr: np.ndarray, dtype: type = np.float32) -> np.ndarray:
    """(n, 5) oriented boxes -> (n, 4, 2) corners in the order (+w+h, -w+h, -w-h, +w-h).

    float32 for the data pipeline by default; the runtime's polygon IoU asks for float64.
    """
    xywhr = np.asarray(xywhr)
    ctr = xywhr[:, None, 0:2]
    cos, sin = np.cos(xywhr[:, 4]), np.sin(xywhr[:, 4])
    vec_w = np.stack((xywhr[:, 2] / 2 * cos, xywhr[:, 2] / 2 * sin), -1)[:, None]
    vec_h = np.stack((-xywhr[:, 3] / 2 * sin, xywhr[:, 3] / 2 * cos), -1)[:, None]
    signs_w = np.array([1, -1, -1, 1], dtype=np.float64)[None, :, None]
    signs_h = np.array([1, 1, -1, -1], dtype=np.float64)[None, :, None]
    return (ctr + signs_w * vec_w + signs_h * vec_h).astype(dtype, copy=False)


def canonical_xywhr(xywhr: np.ndarray) -> np.ndarray:
    """Rewrite (n, 5) oriented boxes with the angle in [0, pi/2), swapping w and h where needed."""
    arr = np.asarray(xywhr, dtype=np.float64)
    w, h, r = arr[:, 2], arr[:, 3], np.mod(arr[:, 4], np.pi)
    swap = r >= HALF_PI
    r = np.where(swap, r - HALF_PI, r)
    # float rounding can leave r == pi/2 after the subtraction: the same box at angle 0, swapped again
    wrap = r >= HALF_PI
    r = np.where(wrap, 0.0, r)
    swap ^= wrap
    return np.stack((arr[:, 0], arr[:, 1], np.where(swap, h, w), np.where(swap, w, h), r), axis=-1)


def corners2xywhr(corners: np.ndarray) -> np.ndarray:
    """(n, 4, 2) quadrilaterals -> (n, 5) canonical minimum-area rectangles.

    The minimum-area enclosing rectangle of a convex polygon has one side collinear with a polygon
    edge (the rotating-calipers theorem), so trying the four edge directions is exact for convex
    quadrilaterals with ordered corners (rectangles, and the parallelograms an affine transform
    makes of them); for other point sets it returns the best of those four candidates.
    """
    pts = np.asarray(corners, dtype=np.float64)
    n = len(pts)
    if n == 0:
        return np.zeros((0, 5), dtype=np.float32)
    edges = np.roll(pts, -1, axis=1) - pts  # (n, 4, 2)
    theta = np.arctan2(edges[..., 1], edges[..., 0])  # (n, 4) candidate angles
    cos, sin = np.cos(theta), np.sin(theta)
    # project every point on every candidate's axes: (n, 4 candidates, 4 points)
    u = pts[:, None, :, 0] * cos[..., None] + pts[:, None, :, 1] * sin[..., None]
    v = -pts[:, None, :, 0] * sin[..., None] + pts[:, None, :, 1] * cos[..., None]
    w, h = u.max(-1) - u.min(-1), v.max(-1) - v.min(-1)
    best = np.argmin(w * h, axis=1)
    rows = np.arange(n)
    w, h, th = w[rows, best], h[rows, best], theta[rows, best]
    uc = (u.max(-1) + u.min(-1))[rows, best] / 2
    vc = (v.max(-1) + v.min(-1))[rows, best] / 2
    c, s = np.cos(th), np.sin(th)
    cx, cy = uc * c - vc * s, uc * s + vc * c
    return canonical_xywhr(np.stack((cx, cy, w, h, th), -1)).astype(np.float32)


def polygon_area(corners: np.ndarray) -> np.ndarray:
    """(n, k, 2) polygons -> (n,) absolute shoelace area."""
    x, y = corners[..., 0], corners[..., 1]
    return 0.5 * np.abs((x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1))


def instance_boxes(idmap: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Tight pixel boxes of ids 1..n in an id (instance) map, vectorised: the labels of the synthetic
    scenes and the visible boxes of the simulator's obstacles.

    Returns ``(xyxy (n, 4) float32 in edge coordinates, pixel counts (n,))``; absent ids get
    count 0 (and a meaningless box).
    """
    h, w = idmap.shape
    counts = np.bincount(idmap.ravel(), minlength=n + 1)[1 : n + 1]
    cols = np.zeros((n + 1, w), bool)
    rows = np.zeros((n + 1, h), bool)
    ys, xs = np.nonzero(idmap)
    ids = idmap[ys, xs]
    cols[ids, xs] = True
    rows[ids, ys] = True
    cols, rows = cols[1:], rows[1:]
    x1 = cols.argmax(1)
    x2 = w - cols[:, ::-1].argmax(1)
    y1 = rows.argmax(1)
    y2 = h - rows[:, ::-1].argmax(1)
    return np.stack((x1, y1, x2, y2), 1).astype(np.float32), counts
