"""Collision geometry and the paper's comparison statistics for the road simulation.

Vehicles are oriented rectangles. Two convex polygons are disjoint exactly when some edge normal
separates their projections (the separating axis theorem), so the largest projection gap over the
four edge normals of two rectangles is positive iff they do not touch; it is also a lower bound of
their Euclidean distance, which makes it a conservative clearance.
"""

from __future__ import annotations

import numpy as np


def rectangle_corners(centre: np.ndarray, heading: np.ndarray, length: float, width: float) -> np.ndarray:
    """Corners (..., 4, 2) of rectangles with centres (..., 2) and headings (...)."""
    centre = np.asarray(centre, np.float64)
    heading = np.asarray(heading, np.float64)
    fwd = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    left = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
    signs = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], np.float64)
    offs = (signs[:, 0, None] * length / 2) * fwd[..., None, :] + (signs[:, 1, None] * width / 2) * left[..., None, :]
    return centre[..., None, :] + offs


def separation(corners_a: np.ndarray, corners_b: np.ndarray) -> np.ndarray:
    """Separating-axis gap (...) between rectangles: > 0 apart, <= 0 touching or overlapping."""
    edges = np.concatenate(
        [corners_a[..., 1:3, :] - corners_a[..., 0:2, :], corners_b[..., 1:3, :] - corners_b[..., 0:2, :]], axis=-2
    )
    axes = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)
    axes = axes / np.linalg.norm(axes, axis=-1, keepdims=True)
    pa = np.einsum("...ci,...ai->...ac", corners_a, axes)  # (..., 4 axes, 4 corners)
    pb = np.einsum("...ci,...ai->...ac", corners_b, axes)
    gap = np.maximum(pb.min(-1) - pa.max(-1), pa.min(-1) - pb.max(-1))
    return gap.max(-1)


def comparison_stats(series: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Peak |value|, standard deviation and mean of each time series (paper 002's comparison:
    speed, lateral acceleration, front-wheel angle, yaw rate)."""
    out = {}
    for name, values in series.items():
        v = np.asarray(values, np.float64)
        out[name] = {"peak": float(np.abs(v).max()), "std": float(v.std()), "mean": float(v.mean())}
    return out
