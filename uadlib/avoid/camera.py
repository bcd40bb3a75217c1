"""The pinhole model of the left (rectified) camera that paper 000's Eqs. 11-15 use."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class PinholeCamera:
    """Focal lengths (fx, fy) and principal point (cx, cy), pixels.

    (cx, cy) is the image centre (u, v) of Eqs. 13-14; image x grows to the right and y downwards.
    """

    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"PinholeCamera.{name} must be a number, got {value!r}") from None
            if not math.isfinite(value):
                raise ValueError(f"PinholeCamera.{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"PinholeCamera needs fx, fy > 0, got fx={self.fx}, fy={self.fy}")

    @classmethod
    def of(cls, camera: Any) -> PinholeCamera:
        """A camera from a PinholeCamera, anything with fx, fy, cx, cy attributes, a
        ``uadlib.stereo.StereoCalibration`` (its rectified left projection P1), anything with a 3x3 ``K``
        (``uadlib.stereo.CameraCalibration``) or a 3x3 intrinsic matrix."""
        if isinstance(camera, PinholeCamera):
            return camera
        if all(hasattr(camera, a) for a in ("fx", "fy", "cx", "cy")):
            return cls(camera.fx, camera.fy, camera.cx, camera.cy)
        if hasattr(camera, "P1"):
            return cls._from_matrix(camera.P1, "P1", (3, 4))
        if hasattr(camera, "K"):
            return cls._from_matrix(camera.K, "K", (3, 3))
        if isinstance(camera, np.ndarray | list | tuple):
            return cls._from_matrix(camera, "the intrinsic matrix", (3, 3))
        raise ValueError(
            f"PinholeCamera.of: cannot read intrinsics from {type(camera).__name__} "
            "(needs fx/fy/cx/cy, P1, K or a 3x3 matrix)"
        )

    @classmethod
    def _from_matrix(cls, matrix: Any, what: str, shape: tuple[int, int]) -> PinholeCamera:
        m = np.asarray(matrix, np.float64)
        if m.shape != shape:
            raise ValueError(f"PinholeCamera.of: {what} must be {shape[0]}x{shape[1]}, got shape {m.shape}")
        return cls(m[0, 0], m[1, 1], m[0, 2], m[1, 2])

    @property
    def hfov(self) -> float:
        """Horizontal field of view, Eq. 11: 2·arctan(cx / fx), radians."""
        return 2.0 * math.atan(self.cx / self.fx)

    @property
    def vfov(self) -> float:
        """Vertical field of view, Eq. 12: 2·arctan(cy / fy), radians."""
        return 2.0 * math.atan(self.cy / self.fy)

    def off_axis_angle(self, x: float, y: float) -> float:
        """Angle between the ray through pixel (x, y) and the optical axis, radians (Δα of Eqs. 14-15)."""
        return math.atan(math.hypot((x - self.cx) / self.fx, (y - self.cy) / self.fy))

    def project_size(self, width_m: float, height_m: float, depth_m: float) -> tuple[float, float]:
        """Pixel (width, height) of a fronto-parallel width_m x height_m rectangle at depth_m."""
        return self.fx * width_m / depth_m, self.fy * height_m / depth_m
