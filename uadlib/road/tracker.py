"""Obstacle tracking for road hazard avoidance: per-frame detections in, tracked obstacles out.

The local planner consumes :class:`TrackEstimate` (position, velocity and their uncertainty), whose
constant-velocity forecasts also become the MPC's obstacle constraints. :class:`ObstacleTracker`
produces them from :class:`ObstacleDetections`, the world-frame positions and covariances that a
detector with stereo ranging reports per frame (paper 002's perception front end).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ObstacleDetections:
    """One frame's detections: ids (K,), world positions (K, 2), their covariances (K, 2, 2)."""

    ids: np.ndarray
    positions: np.ndarray
    covariances: np.ndarray


@dataclass(frozen=True)
class TrackEstimate:
    """A tracked obstacle: id, centre (2,), velocity (2,), position covariance (2, 2)."""

    track_id: int
    position: np.ndarray
    velocity: np.ndarray
    covariance: np.ndarray


class ObstacleTracker:
    """Constant-velocity Kalman filters, one per detected id, run as one batch.

    The detector is assumed to keep ids (a tracking-by-detection front end); the filter turns the noisy
    positions into positions and velocities, which the MPC needs to predict moving vehicles.

    A track whose predicted position has left the camera's view (a car being overtaken) is not missed,
    just unseen: it is kept, predicted, for up to ``max_unseen`` seconds, so the planner still knows
    about the car in its blind spot; a track that should be visible but is not detected is dropped after
    ``max_coast`` seconds.

    Args:
        accel_sigma: white-acceleration process noise, m/s².
        max_coast: seconds a track in view survives without detections.
        max_unseen: seconds a track out of view is kept.
    """

    def __init__(self, accel_sigma: float = 1.0, max_coast: float = 1.5, max_unseen: float = 15.0) -> None:
        self.accel_sigma = accel_sigma
        self.max_coast = max_coast
        self.max_unseen = max_unseen
        self.ids = np.zeros(0, np.int64)
        self.x = np.zeros((0, 4))
        self.P = np.zeros((0, 4, 4))
        self.last_seen = np.zeros(0)

    def predict(self, dt: float) -> None:
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        q = self.accel_sigma**2
        G = np.array([[dt**2 / 2, 0], [0, dt**2 / 2], [dt, 0], [0, dt]])
        self.x = self.x @ F.T
        self.P = F @ self.P @ F.T + q * (G @ G.T)

    def update(
        self, det: ObstacleDetections, t: float, visible: Callable[[np.ndarray], np.ndarray] | None = None
    ) -> None:
        """Fuse one frame's detections; start tracks for new ids, drop stale ones.

        Args:
            visible: maps track positions (K, 2) to whether the sensor could see them now; without it
                every track is taken to be in view.
        """
        known = np.isin(det.ids, self.ids)
        if np.any(known):
            rows = np.searchsorted(self.ids, det.ids[known])
            Hm = np.zeros((2, 4))
            Hm[0, 0] = Hm[1, 1] = 1.0
            P = self.P[rows]
            S = P[:, :2, :2] + det.covariances[known]
            K = P[:, :, :2] @ np.linalg.inv(S)
            innov = det.positions[known] - self.x[rows, :2]
            self.x[rows] += np.einsum("kij,kj->ki", K, innov)
            self.P[rows] = P - K @ (Hm @ P)
            self.last_seen[rows] = t
        if np.any(~known):
            new_ids = det.ids[~known]
            P0 = np.zeros((len(new_ids), 4, 4))
            P0[:, :2, :2] = det.covariances[~known]
            P0[:, 2, 2] = P0[:, 3, 3] = 15.0**2  # unknown velocity: up to ~50 km/h either way
            x0 = np.column_stack([det.positions[~known], np.zeros((len(new_ids), 2))])
            order = np.argsort(np.concatenate([self.ids, new_ids]), kind="stable")
            self.ids = np.concatenate([self.ids, new_ids])[order]
            self.x = np.concatenate([self.x, x0])[order]
            self.P = np.concatenate([self.P, P0])[order]
            self.last_seen = np.concatenate([self.last_seen, np.full(len(new_ids), t)])[order]
        age = t - self.last_seen
        in_view = np.ones(len(self.ids), bool) if visible is None else np.asarray(visible(self.x[:, :2]), bool)
        alive = np.where(in_view, age <= self.max_coast, age <= self.max_unseen)
        self.ids, self.x, self.P, self.last_seen = self.ids[alive], self.x[alive], self.P[alive], self.last_seen[alive]

    def estimates(self) -> list[TrackEstimate]:
        return [
            TrackEstimate(int(i), x[:2].copy(), x[2:].copy(), P[:2, :2].copy())
            for i, x, P in zip(self.ids, self.x, self.P)
        ]
