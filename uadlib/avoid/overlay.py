"""Drawing a decision on the left image, as paper 000's Fig. 12 shows it: the obstacles with their distances,
the centre region (red), the largest obstacle-free area (green) with its centre (a star) and the command."""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from uadlib.avoid.planner import Command

RED = (40, 40, 230)
GREEN = (60, 200, 60)
BOX = (255, 160, 40)
ACTION_COLOURS = {"continue": (60, 200, 60), "slow": (0, 200, 255), "avoid": (0, 140, 255), "hover_rotate": RED}


def command_text(command: Command) -> str:
    """One line: the action and, for ``avoid``, Eqs. 13-15's yaw change, height change and forward distance."""
    text = command.action
    if command.action == "avoid":
        text += (
            f"  yaw {math.degrees(command.yaw_change_rad):+.1f} deg  dh {command.height_change_m:+.2f} m"
            f"  e {command.forward_m:.2f} m"
        )
    if math.isfinite(command.distance_m):
        text += f"  d {command.distance_m:.2f} m"
    return text


def detection_distances(command: Command, n: int) -> list[float]:
    """Algorithm 2's distance of each of ``n`` detections (NaN for any the command did not range)."""
    known = list(command.distances[:n])
    return known + [math.nan] * (n - len(known))


def _rect(img: np.ndarray, box, colour, thickness: int) -> None:
    x1, y1, x2, y2 = (int(round(float(v))) for v in box)
    cv2.rectangle(img, (x1, y1), (x2, y2), colour, thickness, cv2.LINE_AA)


def _label(img: np.ndarray, text: str, origin: tuple[int, int], colour, scale: float) -> None:
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x, y = origin
    y = max(y, th + base)
    cv2.rectangle(img, (x, y - th - base), (x + tw + 2, y), colour, -1)
    cv2.putText(img, text, (x + 1, y - base), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)


def _star(img: np.ndarray, centre: tuple[float, float], radius: float, colour) -> None:
    """A filled five-pointed star (the safe-flight centre of the paper's Fig. 8)."""
    angles = -np.pi / 2 + np.arange(10) * np.pi / 5
    radii = np.where(np.arange(10) % 2 == 0, radius, radius * 0.45)
    pts = np.stack([centre[0] + radii * np.cos(angles), centre[1] + radii * np.sin(angles)], 1)
    cv2.fillPoly(img, [np.round(pts).astype(np.int32)], colour, cv2.LINE_AA)


def draw_decision(image: np.ndarray, detections: Sequence, command: Command) -> np.ndarray:
    """A copy of ``image`` (BGR) with the detections, their distances, the regions and the command drawn."""
    img = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    h, w = img.shape[:2]
    scale = max(0.35, min(w, h) / 900)
    thick = max(1, round(min(w, h) / 320))
    if command.safe_area is not None:
        shade = img.copy()
        x1, y1, x2, y2 = (int(round(float(v))) for v in command.safe_area)
        cv2.rectangle(shade, (x1, y1), (x2, y2), GREEN, -1)
        img = cv2.addWeighted(shade, 0.25, img, 0.75, 0)
        _rect(img, command.safe_area, GREEN, thick)
    if command.safe_centre is not None:
        _star(img, command.safe_centre, 4 + 3 * thick, GREEN)
    _rect(img, command.centre_region, RED, thick)
    for det, dist in zip(detections, detection_distances(command, len(detections))):
        _rect(img, det.xyxy, BOX, thick)
        label = f"{det.name} {dist:.2f} m" if math.isfinite(dist) else f"{det.name} -"
        _label(img, label, (int(det.xyxy[0]), int(det.xyxy[1]) - 1), BOX, scale)
    _label(img, command_text(command), (0, int(28 * scale) + 4), ACTION_COLOURS.get(command.action, RED), scale * 1.2)
    return img
