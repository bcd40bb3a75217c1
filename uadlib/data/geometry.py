"""Polygon geometry of the augmentation pipeline on numpy arrays (no torch).

Every box travelling through the augmentation pipeline is a set of four corners ``(n, 4, 2)`` in
pixel coordinates, so that one geometric transform serves both tasks. Detection boxes are read
back as the axis-aligned hull of the corners (:func:`clipped_bounds` where the image cuts them);
oriented boxes are refitted as the minimum-area rectangle of the (possibly sheared) corners
(:func:`uadlib.core.boxes.corners2xywhr`). :func:`visible_fraction` decides whether a box that
left the image is kept.

The box conversions themselves (``xywh2xyxy``, ``xyxy2corners``, ``xywhr2corners``,
``corners2xywhr``, ``canonical_xywhr``, ``polygon_area`` ...) and the oriented-box convention live
in :mod:`uadlib.core.boxes`, shared with the deployment side.
"""

from __future__ import annotations

import numpy as np

from uadlib.core.boxes import polygon_area


def visible_fraction(corners: np.ndarray, width: float, height: float, grid: int = 8) -> np.ndarray:
    """(n, 4, 2) parallelograms -> (n,) fraction of their area inside [0, width] x [0, height].

    Estimated on a ``grid`` x ``grid`` lattice of cell centres spread bilinearly over each box: an
    exact polygon clip is not needed for a keep-or-drop decision, and the lattice keeps it vectorised.
    """
    if len(corners) == 0:
        return np.zeros(0, dtype=np.float32)
    t = (np.arange(grid) + 0.5) / grid
    a, b = np.meshgrid(t, t, indexing="ij")
    a, b = a.ravel()[None, :, None], b.ravel()[None, :, None]
    c0, c1, c2, c3 = (corners[:, i][:, None, :] for i in range(4))
    pts = (1 - a) * (1 - b) * c0 + a * (1 - b) * c1 + a * b * c2 + (1 - a) * b * c3
    inside = (pts[..., 0] >= 0) & (pts[..., 0] <= width) & (pts[..., 1] >= 0) & (pts[..., 1] <= height)
    return inside.mean(axis=1).astype(np.float32)


def clipped_bounds(corners: np.ndarray, region: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds of convex polygons intersected with a rectangle, vectorised.

    The intersection of a convex polygon with the rectangle ``(x1, y1, x2, y2)`` is spanned by the
    polygon's vertices inside the rectangle, the crossings of its edges with the rectangle's sides,
    and the rectangle's corners inside the polygon; the bounds of those points are exact. (Clipping
    the polygon's hull instead would keep the reach of corners that lie outside the image.)

    Returns:
        ``(xyxy (n, 4), nonempty (n,))``; rows with an empty intersection are meaningless.
    """
    p = np.asarray(corners, np.float64)
    n = len(p)
    if n == 0:
        return np.zeros((0, 4), np.float32), np.zeros(0, bool)
    x1, y1, x2, y2 = (float(v) for v in region)
    q = np.roll(p, -1, axis=1)
    eps = 1e-9
    pts = [p]
    ok = [(p[..., 0] >= x1) & (p[..., 0] <= x2) & (p[..., 1] >= y1) & (p[..., 1] <= y2)]
    for axis, value in ((0, x1), (0, x2), (1, y1), (1, y2)):
        d = q[..., axis] - p[..., axis]
        safe = np.where(np.abs(d) > eps, d, 1.0)
        t = (value - p[..., axis]) / safe
        cross = p + t[..., None] * (q - p)
        cross[..., axis] = value
        lo, hi = (y1, y2) if axis == 0 else (x1, x2)
        other = cross[..., 1 - axis]
        pts.append(cross)
        ok.append((np.abs(d) > eps) & (t >= 0) & (t <= 1) & (other >= lo - eps) & (other <= hi + eps))
    rect = np.array([[x1, y1], [x2, y1], [x2, y2], [x1, y2]])
    edge = q - p
    rel = rect[None, :, None, :] - p[:, None, :, :]  # (n, 4 rect corners, k edges, 2)
    side = edge[:, None, :, 0] * rel[..., 1] - edge[:, None, :, 1] * rel[..., 0]
    inside = ((side >= -eps).all(-1) | (side <= eps).all(-1)) & (polygon_area(p) > eps)[:, None]
    pts.append(np.broadcast_to(rect, (n, 4, 2)))
    ok.append(inside)
    allp, allok = np.concatenate(pts, 1), np.concatenate(ok, 1)
    lo = np.where(allok[..., None], allp, np.inf).min(1)
    hi = np.where(allok[..., None], allp, -np.inf).max(1)
    nonempty = np.asarray(allok.any(1))  # (n,) bool (asarray: for the type checker, a no-op here)
    xyxy = np.concatenate((lo, hi), 1)
    xyxy[~nonempty] = 0.0
    return xyxy.astype(np.float32), nonempty
