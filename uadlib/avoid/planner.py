"""The visual obstacle avoidance algorithm of paper 000 (Algorithm 1, Figs. 6 and 9a) for one frame.

Obstacle branch: an obstacle whose box covers more than ``overlap_threshold`` of the centre region
decides by its Algorithm 2 distance d: (6, 10] m slow, (3, 6] m avoid through the safe area, <= 3 m
hover and rotate, beyond 10 m continue. With several such obstacles the nearest decides (the bands
only grow more urgent as d shrinks). Without one, the centre region's depth D decides: (3, 10] m slow,
(0, 3] m hover and rotate, beyond continue (a wall no detector names, Fig. 12d).

``AvoidanceConfig.mode`` picks how literally:

* "paper": the pseudo-code as written. Any detection sends the frame down the obstacle branch, where
  a detection with S <= 10 %, with d > 10 m or without a valid d says "continue" and D is not looked
  at; D decides only when nothing is detected, and no valid D is not "D <= 10 m": continue. The safe
  area is the largest area no detection box touches, whatever its size.
* "robust" (default): safety rules on top of the paper. D is consulted on every frame and the more
  urgent of the two decisions wins, so that a detection cannot hide an undetected obstacle in front
  of it; an overlapping obstacle without a valid distance is at least "slow" (its distance is
  unknown, not large); no valid D and no ranged obstacle gives ``blind_action``; near depths occupy
  the safe-area grid too, and "avoid" without a free area the drone fits through becomes
  "hover_rotate".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from uadlib.avoid.adaptive import adaptive_distances, as_boxes, as_depth_map, sample_points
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
    """Algorithm 1 on the left camera's detections and depth map, one frame at a time (stateless), in
    ``config.mode`` ("robust" by default, or "paper": the pseudo-code as written).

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

    def depth_regions(self, detections: Sequence[Any], shape: tuple[int, int]) -> list[Box]:
        """Where :meth:`step` reads the depth map for ``detections`` in an image of ``shape`` (H, W), as
        (x1, y1, x2, y2) pixel boxes, end-exclusive: the centre region, and for each detection the pixels
        Algorithm 2 samples. A command "avoid" in robust mode reads more: its safe area counts the near
        depths of the whole frame."""
        boxes, names = _unpack(detections)
        h, w = int(shape[0]), int(shape[1])
        regions = [centre_region(self.camera, (h, w), self.config)]
        if len(boxes):
            points = sample_points(boxes, names, (h, w), self.config)
            for inside, u, v in zip(points.inside, points.u, points.v):
                if inside.any():
                    us, vs = u[inside], v[inside]
                    regions.append((float(us.min()), float(vs.min()), float(us.max() + 1), float(vs.max() + 1)))
        return regions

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
        if cfg.mode == "paper":
            return self._plan_paper(b, names, d, region, distances, overlaps, common)
        return self._plan_robust(b, names, d, region, distances, overlaps, common)

    def _plan_robust(
        self,
        boxes: np.ndarray,
        names: Sequence[str],
        depth: np.ndarray,
        region: Box,
        distances: np.ndarray,
        overlaps: np.ndarray,
        common: dict[str, Any],
    ) -> Command:
        candidates = overlaps > self.config.overlap_threshold
        ranged = candidates & np.isfinite(distances)
        unranged = candidates & ~ranged
        centre = self._centre_decision(depth, region, names, overlaps, unranged)
        if ranged.any():
            i = int(np.argmin(np.where(ranged, distances, np.inf)))
            action = obstacle_action(float(distances[i]), self.config)
            # On a tie the ranged obstacle decides: its command carries the manoeuvre.
            if _URGENCY[action] >= _URGENCY[centre["action"]]:
                common["centre_depth_m"] = centre["centre_depth_m"]
                return self._obstacle_command(i, action, boxes, names, distances, overlaps, depth, common)
        return Command(**centre, **common)

    def _plan_paper(
        self,
        boxes: np.ndarray,
        names: Sequence[str],
        depth: np.ndarray,
        region: Box,
        distances: np.ndarray,
        overlaps: np.ndarray,
        common: dict[str, Any],
    ) -> Command:
        cfg = self.config
        if not len(boxes):  # "If O_i ... Else": nothing detected, the centre depth D decides
            return Command(**self._paper_centre_decision(depth, region), **common)
        # "If S > 10 %" then "If d <= 10 m"; a NaN d fails the comparison like any d > 10 m.
        candidates = overlaps > cfg.overlap_threshold
        deciding = candidates & (distances <= cfg.slow_distance_m)
        if deciding.any():
            i = int(np.argmin(np.where(deciding, distances, np.inf)))
            action = obstacle_action(float(distances[i]), cfg)
            return self._obstacle_command(i, action, boxes, names, distances, overlaps, depth, common)
        return Command(action="continue", **self._paper_continue(names, distances, overlaps, candidates), **common)

    def _paper_continue(
        self, names: Sequence[str], distances: np.ndarray, overlaps: np.ndarray, candidates: np.ndarray
    ) -> dict[str, Any]:
        """The obstacle branch's two "Continue flight" lines: S <= 10 % for every detection, or d > 10 m
        (or no valid d) for every one above it."""
        cfg = self.config
        if not candidates.any():
            return {
                "overlap": float(overlaps.max()),
                "reason": f"{len(names)} detection(s), none covers over {cfg.overlap_threshold:.0%} of the centre "
                "region (D is not consulted when an obstacle is detected): continue",
            }
        ranged = candidates & np.isfinite(distances)
        if ranged.any():
            i = int(np.argmin(np.where(ranged, distances, np.inf)))
            why = f"at {distances[i]:.2f} m, beyond {cfg.slow_distance_m:g} m"
        else:
            i = int(np.argmax(np.where(candidates, overlaps, -1.0)))
            why = f"without a valid distance, so not within {cfg.slow_distance_m:g} m"
        return {
            "distance_m": float(distances[i]),
            "overlap": float(overlaps[i]),
            "obstacle_index": i,
            "reason": f"{names[i]} covers {overlaps[i]:.0%} of the centre region {why}: continue",
        }

    def _paper_centre_decision(self, depth: np.ndarray, region: Box) -> dict[str, Any]:
        """The pseudo-code's "Else" branch: 0 < D <= 3 m hover and rotate, 3 < D <= 10 m slow, otherwise
        (beyond 10 m, clear, or no valid D: "D <= 10 m" does not hold) continue."""
        cfg = self.config
        depth_m = centre_depth(depth, region, self.camera, cfg)
        if math.isfinite(depth_m) and depth_m <= cfg.slow_distance_m:
            action, why = centre_action(depth_m, cfg), f"centre depth D = {depth_m:.2f} m"
        elif math.isnan(depth_m):
            action, why = "continue", f"no valid depth in the centre region, so not D <= {cfg.slow_distance_m:g} m"
        elif depth_m == math.inf:
            action, why = "continue", "nothing in the corridor ahead as far as the depth reaches"
        else:
            action, why = "continue", f"centre depth D = {depth_m:.2f} m"
        return {
            "action": action,
            "distance_m": depth_m,
            "reason": f"no detection; {why}: {_WORDS[action]}",
            "centre_depth_m": depth_m,
        }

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
        if cfg.mode == "paper":
            # "The largest area free of obstacles": only detections occupy, and any size will do.
            grid = occupancy_grid(boxes, depth, cfg, near_depths=False)
            area = largest_free_rectangle(grid, prefer_near=(cam.cx, cam.cy))
            missing = "no area free of detections"
        else:
            grid = occupancy_grid(boxes, depth, cfg)
            need_w, need_h = cam.project_size(*cfg.centre_size_m, dist)
            area = largest_free_rectangle(grid, need_w, need_h, prefer_near=(cam.cx, cam.cy))
            missing = f"no free area fits the drone ({need_w:.0f} x {need_h:.0f} px)"
        if area is None:
            return Command(action="hover_rotate", reason=f"{what}; {missing}: hover and rotate", **base)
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
