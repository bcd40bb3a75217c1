"""The visual obstacle avoidance algorithm of paper 000 (Algorithm 1, Figs. 6 and 9a) for one frame.

Obstacle branch: an obstacle whose box covers more than ``overlap_threshold`` of the centre region
decides by its Algorithm 2 distance d: (6, 10] m slow, (3, 6] m avoid through the safe area, <= 3 m
hover and rotate, beyond 10 m continue. With several such obstacles the nearest decides (the bands
only grow more urgent as d shrinks). Without one, the centre region's depth D decides: (3, 10] m slow,
(0, 3] m hover and rotate, beyond continue (a wall no detector names, Fig. 12d).

Safety rules on top of the paper: an overlapping obstacle without a valid distance is at least
"slow" (its distance is unknown, not large); no valid D and no ranged obstacle gives
``blind_action``; "avoid" without a free area the drone fits through becomes "hover_rotate"; and
(``centre_check_always``, on by default) D is consulted even when an obstacle decides, the more urgent
of the two decisions winning, so that a detection cannot hide an undetected obstacle in front of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from uadlib.avoid.adaptive import adaptive_distances, as_boxes, as_depth_map
from uadlib.avoid.camera import PinholeCamera
from uadlib.avoid.command import Command
from uadlib.avoid.config import AvoidanceConfig
from uadlib.avoid.manoeuvre import manoeuvre
from uadlib.avoid.regions import Box, centre_depth, centre_region, overlap_ratios
from uadlib.avoid.safe_area import largest_free_rectangle, occupancy_grid

_URGENCY = {"continue": 0, "slow": 1, "avoid": 2, "hover_rotate": 3}
_WORDS = {"continue": "continue", "slow": "slow down", "avoid": "avoid", "hover_rotate": "hover and rotate"}


def obstacle_action(distance_m: float, config: AvoidanceConfig) -> str:
    """Algorithm 1's obstacle branch for a ranged obstacle that overlaps the centre region."""
    if distance_m <= config.hover_distance_m:
        return "hover_rotate"
    if distance_m <= config.avoid_distance_m:
        return "avoid"
    if distance_m <= config.slow_distance_m:
        return "slow"
    return "continue"


def centre_action(depth_m: float, config: AvoidanceConfig) -> str:
    """Algorithm 1's no-obstacle branch for a valid centre depth D (> 0)."""
    if depth_m <= config.hover_distance_m:
        return "hover_rotate"
    if depth_m <= config.slow_distance_m:
        return "slow"
    return "continue"


def _unpack(detections: Sequence[Any]) -> tuple[np.ndarray, list[str]]:
    boxes, names = [], []
    for i, det in enumerate(detections):
        try:
            box, name = det.xyxy, det.name
        except AttributeError:
            raise ValueError(f"detections[{i}] needs .xyxy and .name, got {type(det).__name__}") from None
        arr = np.asarray(box, np.float64).reshape(-1)
        if arr.shape != (4,):
            raise ValueError(f"detections[{i}].xyxy must be 4 numbers (x1, y1, x2, y2), got {arr.size}")
        boxes.append(arr)
        names.append(str(name))
    return (np.stack(boxes) if boxes else np.zeros((0, 4))), names


class AvoidancePlanner:
    """Algorithm 1 on the left camera's detections and depth map, one frame at a time (stateless).

    Args:
        camera: the rectified left camera, anything :meth:`PinholeCamera.of` reads.
        config: thresholds and sizes (defaults: ``AvoidanceConfig()``).
    """

    def __init__(self, camera: Any, config: AvoidanceConfig | None = None) -> None:
        config = AvoidanceConfig() if config is None else config
        if not isinstance(config, AvoidanceConfig):
            raise ValueError(f"AvoidancePlanner: config must be an AvoidanceConfig, got {type(config).__name__}")
        self.camera = PinholeCamera.of(camera)
        self.config = config

    def step(self, detections: Sequence[Any], depth: object) -> Command:
        """The command for one frame: ``detections`` (anything with ``.xyxy`` and ``.name``, e.g. a
        ``uadlib.runtime`` result) and the (H, W) depth map in metres that their pixels refer to."""
        boxes, names = _unpack(detections)
        return self.plan(boxes, names, depth)

    def plan(self, boxes: object, names: Sequence[str], depth: object) -> Command:
        """:meth:`step` on arrays: boxes (N, 4) and their N class names."""
        cfg, cam = self.config, self.camera
        d = as_depth_map(depth)
        b = as_boxes(boxes)
        region = centre_region(cam, d.shape, cfg)
        distances = adaptive_distances(b, names, d, cfg)
        overlaps = overlap_ratios(b, region)
        common: dict[str, Any] = {
            "centre_region": region,
            "distances": tuple(float(v) for v in distances),
            "overlaps": tuple(float(v) for v in overlaps),
        }
        candidates = overlaps > cfg.overlap_threshold
        ranged = candidates & np.isfinite(distances)
        unranged = candidates & ~ranged

        obstacle = None
        if ranged.any():
            i = int(np.argmin(np.where(ranged, distances, np.inf)))
            obstacle = (i, obstacle_action(float(distances[i]), cfg))
        centre = None
        if cfg.centre_check_always or not candidates.any() or unranged.any():
            centre = self._centre_decision(d, region, names, overlaps, unranged)

        if obstacle is not None and (centre is None or _URGENCY[obstacle[1]] >= _URGENCY[centre["action"]]):
            i, action = obstacle
            if centre is not None:
                common["centre_depth_m"] = centre["centre_depth_m"]
            return self._obstacle_command(i, action, b, names, distances, overlaps, d, common)
        assert centre is not None  # one of the two branches always runs
        return Command(**centre, **common)

    def _centre_decision(
        self, depth: np.ndarray, region: Box, names: Sequence[str], overlaps: np.ndarray, unranged: np.ndarray
    ) -> dict[str, Any]:
        cfg = self.config
        big = float(overlaps.max()) if len(overlaps) else 0.0
        depth_m = centre_depth(depth, region, self.camera, cfg)
        if depth_m == math.inf:
            action = "continue"
            why = "nothing in the corridor ahead as far as the depth reaches"
        elif math.isfinite(depth_m):
            action = centre_action(depth_m, cfg)
            why = f"centre depth D = {depth_m:.2f} m"
        else:
            action = cfg.blind_action
            why = "no valid depth in the centre region"
        if unranged.any():
            j = int(np.argmax(np.where(unranged, overlaps, -1.0)))
            if _URGENCY[action] < _URGENCY["slow"]:
                action = "slow"
            return {
                "action": action,
                "distance_m": depth_m,
                "overlap": float(overlaps[j]),
                "reason": f"{names[j]} covers {overlaps[j]:.0%} of the centre region without a valid distance; "
                f"{why}: {_WORDS[action]}",
                "obstacle_index": j,
                "centre_depth_m": depth_m,
            }
        return {
            "action": action,
            "distance_m": depth_m,
            "overlap": big,
            "reason": f"no obstacle covers over {cfg.overlap_threshold:.0%} of the centre region; {why}: "
            f"{_WORDS[action]}",
            "centre_depth_m": depth_m,
        }

    def _obstacle_command(
        self,
        i: int,
        action: str,
        boxes: np.ndarray,
        names: Sequence[str],
        distances: np.ndarray,
        overlaps: np.ndarray,
        depth: np.ndarray,
        common: dict[str, Any],
    ) -> Command:
        cfg, cam = self.config, self.camera
        dist, s = float(distances[i]), float(overlaps[i])
        what = f"{names[i]} at {dist:.2f} m covers {s:.0%} of the centre region"
        base = {"distance_m": dist, "overlap": s, "obstacle_index": i, **common}
        if action != "avoid":
            return Command(action=action, reason=f"{what}: {_WORDS[action]}", **base)
        grid = occupancy_grid(boxes, depth, cfg)
        need_w, need_h = cam.project_size(*cfg.centre_size_m, dist)
        area = largest_free_rectangle(grid, need_w, need_h, prefer_near=(cam.cx, cam.cy))
        if area is None:
            return Command(
                action="hover_rotate",
                reason=f"{what}; no free area fits the drone ({need_w:.0f} x {need_h:.0f} px): hover and rotate",
                **base,
            )
        centre = ((area[0] + area[2]) / 2, (area[1] + area[3]) / 2)
        box = boxes[i]
        obstacle_centre = ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
        # d is a depth along the optical axis; Eqs. 14-15 take the range along the obstacle's ray.
        alpha = cam.off_axis_angle(*obstacle_centre)
        m = manoeuvre(cam, centre, obstacle_centre, dist / math.cos(alpha))
        return Command(
            action="avoid",
            yaw_change_rad=m.yaw_change_rad,
            height_change_m=m.height_change_m,
            forward_m=m.forward_m,
            reason=f"{what}: avoid through the free area centred at ({centre[0]:.0f}, {centre[1]:.0f}) px",
            safe_area=area,
            safe_centre=centre,
            **base,
        )
