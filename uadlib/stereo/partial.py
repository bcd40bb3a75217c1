"""SGBM on parts of a frame: the disparity of chosen regions, NaN elsewhere.

A pixel's SGBM disparity depends on more than the pixel: its matching block, the right image up to the
disparity range to its left, and the cost paths SGBM aggregates across the image. Each region is matched
in a window that grows it by ``pad`` pixels on every side and by the disparity range on the left, and
only the region's part of the window (the window less those margins) is kept; overlapping windows are
merged and matched once. Inside the regions the matcher then sees what it sees on the whole frame, up to
the aggregation paths that would have entered the window from farther away (on the rendered 640x480
pair of the tests every disparity in the regions equals the whole frame's with the default 16 px).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from uadlib.stereo.disparity import SGBMConfig, compute_disparity

Rect = tuple[int, int, int, int]  # x1, y1, x2, y2 in pixels, end-exclusive


@dataclass(frozen=True)
class DisparityWindow:
    """A part of the frame matched on its own: SGBM sees ``crop``, and the disparities of ``keep`` (the crop
    less its margins; at the frame's edges nothing is taken off, as the whole frame has the same edge) are kept."""

    crop: Rect
    keep: Rect

    @property
    def area(self) -> int:
        x1, y1, x2, y2 = self.crop
        return (x2 - x1) * (y2 - y1)


def _intersect(a: list[int], b: list[int]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def disparity_windows(
    regions: Iterable[Sequence[float]], shape: tuple[int, int], config: SGBMConfig, pad: int = 16
) -> list[DisparityWindow]:
    """The windows that match ``regions`` (x1, y1, x2, y2 pixel boxes; non-finite or empty ones are skipped)
    in an image of ``shape`` (H, W): one per group of regions whose windows overlap."""
    h, w = int(shape[0]), int(shape[1])
    left = pad + max(config.min_disparity + config.num_disparities, 0)  # what the matcher reads to the left
    right = pad + max(-config.min_disparity, 0)
    margins = (left, pad, right, pad)
    grown: list[list[int]] = []
    for region in regions:
        if not all(math.isfinite(float(v)) for v in region):
            continue
        x1, x2 = min(max(math.floor(region[0]), 0), w), min(max(math.ceil(region[2]), 0), w)
        y1, y2 = min(max(math.floor(region[1]), 0), h), min(max(math.ceil(region[3]), 0), h)
        if x2 > x1 and y2 > y1:
            grown.append([x1 - left, y1 - pad, x2 + right, y2 + pad])
    # Merge until no two windows overlap (a handful of boxes a frame: the quadratic pass is cheap).
    merged = True
    while merged:
        merged = False
        for i in range(len(grown)):
            for j in range(i + 1, len(grown)):
                if _intersect(grown[i], grown[j]):
                    a, b = grown[i], grown.pop(j)
                    grown[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]
                    merged = True
                    break
            if merged:
                break
    # The matcher needs a crop wider than the disparity range (as it needs such a frame): a window at the
    # frame's left edge can be narrower, and is then widened to the right (what it keeps stays the same).
    least = max(config.min_disparity + config.num_disparities, 0) + config.block_size + 1
    windows = []
    for x1, y1, x2, y2 in grown:
        crop = (max(x1, 0), max(y1, 0), min(x2, w), min(y2, h))
        if crop[2] - crop[0] < least:
            crop = (crop[0], crop[1], min(crop[0] + least, w), crop[3])
        keep = (
            x1 + margins[0] if x1 > 0 else 0,
            y1 + margins[1] if y1 > 0 else 0,
            x2 - margins[2] if x2 < w else w,
            y2 - margins[3] if y2 < h else h,
        )
        windows.append(DisparityWindow(crop, keep))
    return windows


def partial_disparity(
    left: np.ndarray,
    right: np.ndarray,
    regions: Iterable[Sequence[float]],
    config: SGBMConfig | None = None,
    pad: int = 16,
    full_share: float = 0.8,
) -> np.ndarray:
    """:func:`uadlib.stereo.disparity.compute_disparity` inside ``regions`` only: float32 (H, W), NaN outside
    the windows' kept parts (and where SGBM found no match).

    When the windows would cover ``full_share`` of the frame or more, the whole frame is matched instead
    (one pass is then cheaper than the windows' overlapping margins).
    """
    config = config or SGBMConfig()
    if left.shape != right.shape:
        raise ValueError(f"left {left.shape} and right {right.shape} images must have the same shape")
    h, w = left.shape[:2]
    windows = disparity_windows(regions, (h, w), config, pad)
    if sum(win.area for win in windows) >= full_share * h * w:
        return compute_disparity(left, right, config)
    out = np.full((h, w), np.nan, np.float32)
    for win in windows:
        x1, y1, x2, y2 = win.crop
        disp = compute_disparity(
            np.ascontiguousarray(left[y1:y2, x1:x2]), np.ascontiguousarray(right[y1:y2, x1:x2]), config
        )
        k1, l1, k2, l2 = win.keep
        out[l1:l2, k1:k2] = disp[l1 - y1 : l2 - y1, k1 - x1 : k2 - x1]
    return out
