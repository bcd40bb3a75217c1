"""The camera of the obstacle world: an ideal rectified stereo rig and the left camera's pose.

World frame: X right (east), Y up, Z forward (north) at yaw 0; the ground is the plane Y = 0.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StereoRig:
    """An ideal rectified stereo pair; the right camera sits ``baseline_m`` along +x of the left one.

    Both cameras share the intrinsics ``K`` (square pixels, principal point at the image centre in
    pixel-centre coordinates: pixel ``(u, v)`` has its centre at integer ``u, v``).
    """

    width: int = 640
    height: int = 480
    focal_px: float = 700.0
    baseline_m: float = 0.12

    def __post_init__(self) -> None:
        if int(self.width) < 8 or int(self.height) < 8:
            raise ValueError(f"StereoRig: image must be at least 8x8 pixels, got {self.width}x{self.height}")
        if not (self.focal_px > 0 and self.baseline_m > 0):
            raise ValueError(
                f"StereoRig: focal_px and baseline_m must be positive, got {self.focal_px}, {self.baseline_m}"
            )

    @property
    def fx(self) -> float:
        return float(self.focal_px)

    @property
    def fy(self) -> float:
        return float(self.focal_px)

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    @property
    def K(self) -> np.ndarray:
        """3x3 float64 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, width: int, height: int) -> StereoRig:
        """The same rig at another resolution; the focal length scales with the width (same horizontal view)."""
        return StereoRig(int(width), int(height), self.focal_px * int(width) / self.width, self.baseline_m)

    def rays(self) -> np.ndarray:
        """(H, W, 3) float64 camera-frame ray of every pixel, ``((u - cx) / f, (v - cy) / f, 1)``.

        The ray parameter of a hit is therefore its depth Z along the optical axis. Read-only, cached.
        """
        return pixel_rays(int(self.width), int(self.height), float(self.focal_px))


@functools.lru_cache(maxsize=8)
def pixel_rays(width: int, height: int, focal: float) -> np.ndarray:
    """(H, W, 3) read-only camera-frame rays ``((u - cx) / f, (v - cy) / f, 1)`` of a centred pinhole camera."""
    u = (np.arange(width, dtype=np.float64) - (width - 1) / 2.0) / focal
    v = (np.arange(height, dtype=np.float64) - (height - 1) / 2.0) / focal
    rays = np.empty((height, width, 3))
    rays[..., 0] = u[None, :]
    rays[..., 1] = v[:, None]
    rays[..., 2] = 1.0
    rays.flags.writeable = False
    return rays


@dataclass(frozen=True)
class Pose:
    """The left camera's pose in the world.

    ``yaw`` turns to the right (towards +X): the camera looks along ``(sin yaw, 0, cos yaw)`` when
    level. ``pitch`` raises the nose, ``roll`` lowers the right side (both small; for variety).
    """

    x: float = 0.0
    z: float = 0.0
    altitude: float = 1.5
    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0

    @property
    def centre(self) -> np.ndarray:
        """The left camera's optical centre ``(x, altitude, z)`` in world metres."""
        return np.array([self.x, self.altitude, self.z], np.float64)

    @property
    def rotation(self) -> np.ndarray:
        """3x3 camera-to-world matrix: its columns are the camera's x (right), y (down) and z (forward) axes."""
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        forward = np.array([sy * cp, sp, cy * cp])
        right = np.array([cy, 0.0, -sy])
        down = -np.array([-sy * sp, cp, -cy * sp])
        right, down = cr * right + sr * down, cr * down - sr * right
        return np.stack([right, down, forward], axis=1)

    def world_to_camera(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3) left-camera coordinates (x right, y down, z forward)."""
        p = np.asarray(points, np.float64).reshape(-1, 3)
        return (p - self.centre) @ self.rotation

    def camera_to_world(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) left-camera coordinates -> (N, 3) world points."""
        p = np.asarray(points, np.float64).reshape(-1, 3)
        return p @ self.rotation.T + self.centre


def project(rig: StereoRig, pose: Pose, points: np.ndarray) -> np.ndarray:
    """(N, 3) world points -> (N, 3) ``(u, v, Z)`` in the left image (pixel-centre coordinates) and depth."""
    cam = pose.world_to_camera(points)
    z = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = rig.fx * cam[:, 0] / z + rig.cx
        v = rig.fy * cam[:, 1] / z + rig.cy
    return np.stack([u, v, z], axis=1)
