"""Polyline paths: arc length, projection of a point, interpolation, look-ahead intersection."""

from __future__ import annotations

import numpy as np


class ReferencePath:
    """A piecewise-linear path through (M, 2) points, optionally closed into a loop.

    Projections and look-ahead searches are vectorised over all segments.
    """

    def __init__(self, points: np.ndarray, closed: bool = False) -> None:
        pts = np.asarray(points, np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError(f"ReferencePath needs (M >= 2, 2) points, got shape {pts.shape}")
        if closed and not np.allclose(pts[0], pts[-1]):
            pts = np.vstack([pts, pts[:1]])
        seg = np.diff(pts, axis=0)
        lengths = np.linalg.norm(seg, axis=1)
        if np.any(lengths <= 0):
            raise ValueError("ReferencePath has repeated consecutive points (zero-length segment)")
        self.points = pts
        self.closed = closed
        self._seg = seg
        self._len = lengths
        self.s = np.concatenate([[0.0], np.cumsum(lengths)])

    @classmethod
    def straight(cls, start: tuple[float, float], heading: float, length: float, spacing: float = 1.0) -> ReferencePath:
        n = max(int(np.ceil(length / spacing)), 1)
        t = np.linspace(0.0, length, n + 1)
        return cls(np.column_stack([start[0] + t * np.cos(heading), start[1] + t * np.sin(heading)]))

    @classmethod
    def circle(cls, centre: tuple[float, float], radius: float, n: int = 360) -> ReferencePath:
        """Counter-clockwise closed circle."""
        th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        return cls(np.column_stack([centre[0] + radius * np.cos(th), centre[1] + radius * np.sin(th)]), closed=True)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def _wrap(self, s: np.ndarray) -> np.ndarray:
        return np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)

    def project(self, point: np.ndarray) -> tuple[float, float, int]:
        """Closest point on the path: (arc length s, signed lateral offset (left positive), segment)."""
        p = np.asarray(point, np.float64)
        rel = p - self.points[:-1]
        t = np.clip(np.einsum("ij,ij->i", rel, self._seg) / self._len**2, 0.0, 1.0)
        foot = self.points[:-1] + t[:, None] * self._seg
        d2 = np.sum((p - foot) ** 2, axis=1)
        i = int(np.argmin(d2))
        cross = self._seg[i, 0] * rel[i, 1] - self._seg[i, 1] * rel[i, 0]
        return float(self.s[i] + t[i] * self._len[i]), float(np.sign(cross) * np.sqrt(d2[i])), i

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        """Positions (..., 2) at arc lengths s (clipped, or wrapped on a closed path)."""
        s = self._wrap(np.asarray(s, np.float64))
        i = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self._len) - 1)
        t = (s - self.s[i]) / self._len[i]
        return self.points[i] + t[..., None] * self._seg[i]

    def heading_at(self, s: np.ndarray | float) -> np.ndarray:
        s = self._wrap(np.asarray(s, np.float64))
        i = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self._len) - 1)
        return np.arctan2(self._seg[i, 1], self._seg[i, 0])

    def lookahead_point(self, centre: np.ndarray, radius: float, s_from: float) -> np.ndarray:
        """First point ahead of arc length ``s_from`` at distance ``radius`` from ``centre``.

        Solves |p0 + t·seg - c|² = r² for every segment at once and keeps the solution with the smallest
        arc length beyond ``s_from``. When the circle misses the path ahead (the vehicle is more than
        ``radius`` off it), the point ``radius`` further along the path is used instead.
        """
        c = np.asarray(centre, np.float64)
        f = self.points[:-1] - c
        a = self._len**2
        b = 2 * np.einsum("ij,ij->i", f, self._seg)
        cc = np.einsum("ij,ij->i", f, f) - radius**2
        disc = b**2 - 4 * a * cc
        ok = disc >= 0
        root = np.sqrt(np.where(ok, disc, 0.0))
        # The far root (+) is where a segment leaves the circle, i.e. the forward crossing.
        t = (-b + root) / (2 * a)
        ok &= (t >= 0) & (t <= 1)
        s_hit = self.s[:-1] + t * self._len
        ahead = s_hit - s_from
        if self.closed:
            ahead = np.mod(ahead, self.length)
        ok &= ahead >= -1e-9
        if not np.any(ok):
            return self.point_at(s_from + radius)
        i = int(np.argmin(np.where(ok, ahead, np.inf)))
        return self.points[i] + t[i] * self._seg[i]
