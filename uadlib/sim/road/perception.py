"""Perception stand-in of the road simulation: a simulated detector with stereo ranging.

Paper 002 feeds its planner with detected vehicles and their distance and position from the stereo
disparity map, and compares the avoidance of the baseline and the improved detector. Running a
detector and SGBM on rendered frames at every control step would cost seconds per step, so the sensor
here simulates what that pipeline returns: the true obstacle is projected into the left camera of the
paper's stereo camera (Table 1: 120 mm baseline, 2.12 mm focal length, 2 µm pixels, so f = 1060 px
at 2208×1242), the detector's box centre jitters by ``pixel_sigma`` px, the disparity by
``disparity_sigma`` px (then quantised to SGBM's 1/16 px), detections drop out at ``miss_rate``, and the
depth and position are recovered exactly as :mod:`uadlib.stereo` does (Z = f·B/d, X = (u - c_x)·Z/f).
Depth noise therefore grows as Z²: the dominant error of short-baseline stereo. Its output feeds
the vehicle-side tracker, :class:`uadlib.road.tracker.ObstacleTracker`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uadlib.road.tracker import ObstacleDetections
from uadlib.stereo.disparity import depth_from_disparity, depth_sigma


@dataclass(frozen=True)
class StereoSensorConfig:
    """The simulated detector + stereo ranging.

    Attributes:
        focal_px, baseline, image_width: the camera (defaults: paper 002 Table 1).
        mount_offset: camera position ahead of the rear axle, metres.
        max_range: farthest depth reported, metres.
        disparity_sigma: disparity noise, pixels.
        pixel_sigma: box-centre noise, pixels.
        miss_rate: probability that a visible vehicle is not detected in a frame.
    """

    focal_px: float = 1060.0
    baseline: float = 0.12
    image_width: int = 2208
    mount_offset: float = 1.5
    max_range: float = 90.0
    disparity_sigma: float = 0.1
    pixel_sigma: float = 1.0
    miss_rate: float = 0.05

    @property
    def half_fov(self) -> float:
        return float(np.arctan2(self.image_width / 2, self.focal_px))


# "clean" stands for paper 002's improved detector and "noisy" for its YOLOv5s baseline. The miss rates
# are one minus their recalls (Table 2: R = 0.896 and 0.833); the box and disparity jitters are modelling
# choices (looser boxes mix more background into the disparity window), not numbers from the paper.
SENSOR_PRESETS = {
    "clean": StereoSensorConfig(disparity_sigma=0.1, pixel_sigma=1.5, miss_rate=1 - 0.896),
    "noisy": StereoSensorConfig(disparity_sigma=0.3, pixel_sigma=4.0, miss_rate=1 - 0.833),
}


class StereoSensor:
    """Turns true obstacle centres into noisy world-frame detections for an ego pose."""

    def __init__(self, config: StereoSensorConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng

    def _camera_frame(self, ego: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, ...]:
        """(camera position, Z forward, X right, image column u) of world points (M, 2)."""
        c = self.config
        x, y, psi = float(ego[0]), float(ego[1]), float(ego[2])
        cos, sin = np.cos(psi), np.sin(psi)
        cam = np.array([x + c.mount_offset * cos, y + c.mount_offset * sin])
        rel = np.asarray(centres, np.float64).reshape(-1, 2) - cam
        # Camera frame: Z forward, X to the right (world left is +y in the ego frame).
        Z = rel[:, 0] * cos + rel[:, 1] * sin
        X = rel[:, 0] * sin - rel[:, 1] * cos
        with np.errstate(divide="ignore", invalid="ignore"):
            u = c.image_width / 2 + c.focal_px * X / Z
        return cam, Z, X, u

    def in_view(self, ego: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Whether points (M, 2) are inside the camera's field of view and range."""
        _, Z, _, _ = self._camera_frame(ego, centres)
        return self.in_angle(ego, centres) & (Z <= self.config.max_range)

    def in_angle(self, ego: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Whether points (M, 2) are inside the camera's horizontal field of view, at any range."""
        c = self.config
        _, Z, _, u = self._camera_frame(ego, centres)
        return (Z > 1.0) & (np.abs(u - c.image_width / 2) <= c.image_width / 2)

    def observe(self, ego: np.ndarray, centres: np.ndarray, ids: np.ndarray) -> ObstacleDetections:
        """Detect obstacles with centres (M, 2) from the ego state (x, y, ψ, v)."""
        c = self.config
        psi = float(ego[2])
        cos, sin = np.cos(psi), np.sin(psi)
        cam, Z, X, u = self._camera_frame(ego, centres)
        cx = c.image_width / 2
        visible = self.in_view(ego, centres)
        visible &= self.rng.random(len(Z)) >= c.miss_rate
        Z, X, u, ids = Z[visible], X[visible], u[visible], np.asarray(ids)[visible]
        d = c.focal_px * c.baseline / Z + self.rng.normal(0.0, c.disparity_sigma, len(Z))
        d = np.round(d * 16) / 16  # SGBM's fixed-point disparity
        u_meas = u + self.rng.normal(0.0, c.pixel_sigma, len(Z))
        Z_meas = depth_from_disparity(d, c.focal_px, c.baseline).astype(np.float64)
        keep = np.isfinite(Z_meas)
        Z_meas, u_meas, ids = Z_meas[keep], u_meas[keep], ids[keep]
        X_meas = (u_meas - cx) * Z_meas / c.focal_px
        world = np.column_stack(
            [
                cam[0] + Z_meas * cos + X_meas * sin,
                cam[1] + Z_meas * sin - X_meas * cos,
            ]
        )
        return ObstacleDetections(ids, world, self._covariance(Z_meas, X_meas, psi))

    def _covariance(self, Z: np.ndarray, X: np.ndarray, psi: float) -> np.ndarray:
        """First-order measurement covariance in the world frame (what the tracker should trust)."""
        c = self.config
        sz = depth_sigma(Z, c.focal_px, c.baseline, max(c.disparity_sigma, 1 / 32))
        sx_pix = Z * c.pixel_sigma / c.focal_px
        # X = (u - cx)·Z/f inherits the depth error through the bearing X/Z.
        cov_cam = np.zeros((len(Z), 2, 2))
        cov_cam[:, 0, 0] = sz**2
        cov_cam[:, 1, 1] = sx_pix**2 + (X / Z * sz) ** 2
        cov_cam[:, 0, 1] = cov_cam[:, 1, 0] = (X / Z) * sz**2
        # Rows of the camera-to-world rotation: world = Z·(cos, sin) + X·(sin, -cos).
        Rcw = np.array([[np.cos(psi), np.sin(psi)], [np.sin(psi), -np.cos(psi)]])
        return Rcw @ cov_cam @ Rcw.T
