"""Simulated world for the landing study: a moving vehicle carrying a marker, a detector, a range finder.

The platform is a vehicle (the paper's secondary, large target) whose roof carries the small landing
marker (the 50 cm pattern). The detector is the pinhole forward model of
:mod:`uadlib.landing.pixel_metric` with Gaussian pixel noise, random dropouts and blackout windows;
it reports the centre of the target's box clipped to the image (so a truncated vehicle is seen off
centre) when enough of the box is visible, and the small marker with a probability that falls off as
its apparent size shrinks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uadlib.landing.pixel_metric import DownwardCamera, attitude_matrix, project_ground_point


@dataclass(frozen=True)
class PlatformSpec:
    """Vehicle geometry and motion: v(t) = mean + ramp t + amplitude sin(2 pi t / period), constant yaw rate."""

    length_m: float = 4.0
    width_m: float = 1.8
    height_m: float = 1.5
    marker_size_m: float = 0.5
    marker_offset_m: tuple[float, float] = (-0.4, 0.0)  # marker centre in the vehicle frame (x forward)
    speed_mean: float = 1.0
    speed_ramp: float = 0.0  # m/s^2
    speed_amplitude: float = 0.0
    speed_period_s: float = 10.0
    yaw_rate_deg_s: float = 0.0


class Platform:
    """Integrates the platform's planar motion and answers geometric queries about it."""

    def __init__(self, spec: PlatformSpec, position=(0.0, 0.0), heading_rad: float = 0.0) -> None:
        self.spec = spec
        self.position = np.asarray(position, float).copy()
        self.heading = heading_rad
        self.t = 0.0

    def speed(self, t: float) -> float:
        s = self.spec
        return s.speed_mean + s.speed_ramp * t + s.speed_amplitude * np.sin(2 * np.pi * t / s.speed_period_s)

    def velocity(self) -> np.ndarray:
        return self.speed(self.t) * np.array([np.cos(self.heading), np.sin(self.heading)])

    def step(self, dt: float) -> None:
        self.heading += np.radians(self.spec.yaw_rate_deg_s) * dt
        self.position = self.position + self.velocity() * dt
        self.t += dt

    def to_world(self, local_xy: np.ndarray) -> np.ndarray:
        """Vehicle-frame points (..., 2) -> world (..., 2)."""
        c, s = np.cos(self.heading), np.sin(self.heading)
        local = np.asarray(local_xy, float)
        return self.position + local @ np.array([[c, s], [-s, c]])

    def marker_position(self) -> np.ndarray:
        return self.to_world(np.asarray(self.spec.marker_offset_m))

    def corners(self, which: str) -> np.ndarray:
        """World (4, 2) corners of the roof ("large") or of the marker ("small")."""
        signs = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], float)
        if which == "large":
            return self.to_world(signs * [self.spec.length_m / 2, self.spec.width_m / 2])
        half = self.spec.marker_size_m / 2
        return self.to_world(signs * half + np.asarray(self.spec.marker_offset_m))

    def on_roof(self, xy: np.ndarray) -> bool:
        c, s = np.cos(self.heading), np.sin(self.heading)
        d = np.asarray(xy, float) - self.position
        along, across = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        return abs(along) <= self.spec.length_m / 2 and abs(across) <= self.spec.width_m / 2


@dataclass(frozen=True)
class LandingSensorSpec:
    """Noise and availability of the simulated sensors."""

    pixel_noise_px: tuple[float, float] = (3.0, 1.0)  # per box edge: large target, small marker
    dropout_prob: float = 0.1
    blackouts: tuple[tuple[float, float], ...] = ()  # (start, end) windows with no detections at all
    min_visible_fraction: float = 0.6  # share of the target's box inside the image needed to detect it
    small_min_px: float = 20.0  # apparent marker size below which it is never detected
    small_full_px: float = 40.0  # ... and above which it is detected like the large target
    range_noise_m: float = 0.02
    attitude_noise_deg: float = 0.2
    nav_noise_std: tuple[float, float, float] = (0.02, 0.02, 0.05)


def detect_platform(
    platform: Platform,
    drone_pos: np.ndarray,
    roll: float,
    pitch: float,
    camera: DownwardCamera,
    sensors: LandingSensorSpec,
    t: float,
    rng: np.random.Generator,
) -> dict:
    """Simulated detector output for one frame: {"large": box | None, "small": box | None}.

    A box is (u1, v1, u2, v2) in processed-image pixels relative to the image centre.
    """
    height = drone_pos[2] - platform.spec.height_m
    out: dict = {"large": None, "small": None}
    if height <= 0.05 or any(a <= t <= b for a, b in sensors.blackouts):
        return out
    half = np.asarray(camera.image_resolution, float) / 2
    for index, which in enumerate(("large", "small")):
        pixels, _ = project_ground_point(platform.corners(which) - drone_pos[:2], height, roll, pitch, camera)
        if np.isnan(pixels).any():  # a corner behind the camera: the target fills the view
            continue
        lo, hi = pixels.min(axis=0), pixels.max(axis=0)
        lo_c, hi_c = np.maximum(lo, -half), np.minimum(hi, half)
        area = np.prod(hi - lo)
        visible = np.prod(np.clip(hi_c - lo_c, 0.0, None)) / area if area > 0 else 0.0
        if visible < sensors.min_visible_fraction:
            continue
        prob = 1.0 - sensors.dropout_prob
        if which == "small":
            size = (hi - lo).max()
            prob *= float(np.clip((size - sensors.small_min_px) / (sensors.small_full_px - sensors.small_min_px), 0, 1))
        if rng.random() < prob:
            # A truncated target is boxed where it is visible (its centre is biased towards the image
            # centre); boxes are clipped to the image as a detector's post-processing does.
            exact = np.concatenate([lo_c, hi_c])
            cut = exact != np.concatenate([lo, hi])  # an edge at the border stays there
            noisy = np.where(cut, exact, exact + rng.normal(0.0, sensors.pixel_noise_px[index], 4))
            out[which] = np.clip(noisy, np.tile(-half, 2), np.tile(half, 2))
    return out


def range_reading(platform: Platform, drone_pos: np.ndarray, roll: float, pitch: float) -> float:
    """Distance along the body's -z axis to the roof if the beam lands on it, else to the road (z = 0)."""
    beam = -attitude_matrix(roll, pitch)[:, 2]
    roof_dist = (drone_pos[2] - platform.spec.height_m) / -beam[2]
    if roof_dist > 0 and platform.on_roof(drone_pos[:2] + roof_dist * beam[:2]):
        return float(roof_dist)
    return float(drone_pos[2] / -beam[2])
