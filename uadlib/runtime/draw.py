"""Annotated images: boxes (axis-aligned or oriented) with class name and confidence, drawn with OpenCV."""

from __future__ import annotations

import colorsys

import cv2
import numpy as np

from uadlib.runtime.results import ImageResult


def colour(cls: int) -> tuple[int, int, int]:
    """A BGR colour per class id: hues spread by the golden ratio, so neighbouring ids differ."""
    r, g, b = colorsys.hsv_to_rgb((cls * 0.618034) % 1.0, 0.85, 0.95)
    return int(b * 255), int(g * 255), int(r * 255)


def draw_result(img: np.ndarray, result: ImageResult, line_width: int | None = None, labels: bool = True) -> np.ndarray:
    """A copy of the BGR ``img`` with ``result``'s detections drawn on it."""
    out = img.copy()
    lw = line_width or max(1, round(sum(out.shape[:2]) / 2 * 0.003))
    scale = lw / 3
    for det, poly in zip(result, result.polygons):
        c = colour(det.cls)
        pts = np.round(poly).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], isClosed=True, color=c, thickness=lw, lineType=cv2.LINE_AA)
        if not labels:
            continue
        text = f"{det.name} {det.conf:.2f}"
        (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, max(lw - 1, 1))
        x, y = int(pts[:, 0, 0].min()), int(pts[:, 0, 1].min())
        y = y if y - th - base >= 0 else y + th + base  # keep the label inside the image
        cv2.rectangle(out, (x, y - th - base), (x + tw, y), c, -1, cv2.LINE_AA)
        cv2.putText(
            out, text, (x, y - base), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), max(lw - 1, 1), cv2.LINE_AA
        )
    return out
