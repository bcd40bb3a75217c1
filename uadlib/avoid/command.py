"""The action command Algorithm 1 outputs for one frame."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from uadlib.avoid.config import ACTIONS

Box = tuple[float, float, float, float]


def _json(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, tuple | list):
        return [_json(v) for v in value]
    return value


@dataclass(frozen=True)
class Command:
    """What the drone does next (paper 000, Algorithm 1 and Eqs. 13-15).

    Attributes:
        action: "continue", "slow", "avoid" (fly to the safe area) or "hover_rotate" (hover and rotate
            360° to find a safe area).
        yaw_change_rad: Δβ of Eq. 13, >= 0 turns right; 0.0 unless "avoid".
        height_change_m: Δh of Eq. 14 in the paper's sign, <= 0 RISES (image y points down); 0.0 unless
            "avoid".
        forward_m: e of Eq. 15, the horizontal distance to the safe area's centre; 0.0 unless "avoid".
        distance_m: the distance the decision used: the deciding obstacle's d (Algorithm 2, depth along
            the optical axis) or the centre region's depth D; NaN when neither was valid (in paper mode
            also when no detection covers over the threshold), +inf when D found the corridor ahead
            clear as far as the depth reaches.
        overlap: S of the deciding obstacle; when the centre depth D decided, the largest S of any
            detection (all at or below the threshold), 0.0 without detections.
        reason: a short human-readable explanation.
        safe_area: (x1, y1, x2, y2) pixels of the chosen free area ("avoid" only), else None.
        safe_centre: its centre (dx, dy) in pixels, else None.
        centre_region: (x1, y1, x2, y2) pixels of the centre region, clipped to the image.
        distances: Algorithm 2's distance of every detection, in input order (NaN where not ranged).
        overlaps: S of every detection, in input order.
        obstacle_index: index of the deciding detection, None when the centre depth decided (or, in
            paper mode, when no detection covers over the threshold).
        centre_depth_m: D of the centre region when it was computed (+inf: clear), else NaN.
    """

    action: str
    yaw_change_rad: float = 0.0
    height_change_m: float = 0.0
    forward_m: float = 0.0
    distance_m: float = math.nan
    overlap: float = 0.0
    reason: str = ""
    safe_area: Box | None = None
    safe_centre: tuple[float, float] | None = None
    centre_region: Box = (0.0, 0.0, 0.0, 0.0)
    distances: tuple[float, ...] = ()
    overlaps: tuple[float, ...] = ()
    obstacle_index: int | None = None
    centre_depth_m: float = math.nan

    def __post_init__(self) -> None:
        if self.action not in ACTIONS:
            raise ValueError(f"Command.action must be one of {ACTIONS}, got {self.action!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: tuples become lists and NaN / inf become None."""
        return {f.name: _json(getattr(self, f.name)) for f in fields(self)}
