"""The avoidance command of paper 000 (Sec. 3.3.4, Eqs. 13-15) from the safe area's centre.

Signs follow the paper and the image axes (x right, y down): Δβ >= 0 turns right, Δh <= 0 rises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uadlib.avoid.camera import PinholeCamera


@dataclass(frozen=True)
class Manoeuvre:
    """yaw_change_rad Δβ (>= 0 right), height_change_m Δh (<= 0 up), forward_m e, off_axis_rad Δα."""

    yaw_change_rad: float
    height_change_m: float
    forward_m: float
    off_axis_rad: float


def manoeuvre(
    camera: PinholeCamera, safe_centre: tuple[float, float], obstacle_centre: tuple[float, float], range_m: float
) -> Manoeuvre:
    """Eqs. 13-15 for a safe-area centre (dx, dy) and an obstacle at ``range_m`` along the ray through its
    box centre.

    Δβ = arctan((dx - u) / fx) (Eq. 13), Δh = d·cos(Δα)·(dy - v) / fy (Eq. 14),
    e = d·cos(Δα) / cos(Δβ) (Eq. 15), with (u, v) = (cx, cy) and Δα the angle between the obstacle's
    ray and the optical axis, so d·cos(Δα) is the obstacle's depth.
    """
    dx, dy = safe_centre
    yaw = math.atan((dx - camera.cx) / camera.fx)
    alpha = camera.off_axis_angle(*obstacle_centre)
    ahead = range_m * math.cos(alpha)
    return Manoeuvre(
        yaw_change_rad=yaw,
        height_change_m=ahead * (dy - camera.cy) / camera.fy,
        forward_m=ahead / math.cos(yaw),
        off_axis_rad=alpha,
    )
