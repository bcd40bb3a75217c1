"""The centre region of paper 000 (Sec. 3.3.3, Fig. 8), the overlap ratio S of Algorithm 1 and the
depth D of the centre region."""

from __future__ import annotations

import math

import numpy as np

from uadlib.avoid.adaptive import as_boxes, valid_depths
from uadlib.avoid.camera import PinholeCamera
from uadlib.avoid.config import AvoidanceConfig

Box = tuple[float, float, float, float]


def centre_region(camera: PinholeCamera, shape: tuple[int, int], config: AvoidanceConfig) -> Box:
    """The centre region (x1, y1, x2, y2) in pixels, clipped to an image of ``shape`` (H, W).

    It is the projection of the ``centre_square_m`` square ``centre_distance_m`` ahead, grown by the
    drone's width and height (the square swept by the drone's cross-section, a Minkowski sum), centred
    on the principal point (cx, cy).
    """
    h, w = int(shape[0]), int(shape[1])
    width_m, height_m = config.centre_size_m
    width_px, height_px = camera.project_size(width_m, height_m, config.centre_distance_m)
    x1 = min(max(camera.cx - width_px / 2, 0.0), float(w))
    x2 = min(max(camera.cx + width_px / 2, 0.0), float(w))
    y1 = min(max(camera.cy - height_px / 2, 0.0), float(h))
    y2 = min(max(camera.cy + height_px / 2, 0.0), float(h))
    return x1, y1, x2, y2


def region_area(region: Box) -> float:
    return max(region[2] - region[0], 0.0) * max(region[3] - region[1], 0.0)


def overlap_ratios(boxes: object, region: Box) -> np.ndarray:
    """S of Algorithm 1 for every box: area(box ∩ region) / area(region), (N,) in [0, 1].

    0 for non-finite boxes and when the region is empty.
    """
    b = as_boxes(boxes)
    area = region_area(region)
    finite = np.isfinite(b).all(1)
    if area <= 0 or not len(b):
        return np.zeros(len(b))
    safe = np.where(finite[:, None], b, 0.0)
    iw = np.clip(np.minimum(safe[:, 2], region[2]) - np.maximum(safe[:, 0], region[0]), 0.0, None)
    ih = np.clip(np.minimum(safe[:, 3], region[3]) - np.maximum(safe[:, 1], region[1]), 0.0, None)
    return np.where(finite, iw * ih / area, 0.0)


def _pixel_samples(lo: float, hi: float, size: int, n_max: int) -> np.ndarray:
    """Indices of at most ``n_max`` evenly spread pixels among those overlapping [lo, hi)."""
    first, last = max(math.floor(lo), 0), min(math.ceil(hi), size)
    count = last - first
    if count <= 0:
        return np.zeros(0, np.int64)
    n = min(count, n_max)
    return first + ((np.arange(n) + 0.5) * count / n).astype(np.int64)


def centre_depth(depth: np.ndarray, region: Box, camera: PinholeCamera, config: AvoidanceConfig) -> float:
    """D of Algorithm 1: the depth at which ``centre_blocked_fraction`` of the corridor ahead is covered.

    The corridor is the centre region's metric cross-section (the square grown by the drone) carried
    straight ahead along the optical axis. Up to ``centre_distance_m`` the region's pixels all look into
    it; beyond, only points within half its width and height of the axis do (with
    ``centre_corridor=False`` every point counts). Each valid sample covers a share of the corridor's
    cross-section that visible in the region: 1/n (n valid samples) up to ``centre_distance_m``, (Z/Z0)²/n
    beyond, as a pixel's footprint grows with Z² while the corridor keeps its size. D is the smallest
    depth at which the covered shares of the nearer samples add up to the fraction; +inf when they never
    do (the corridor is clear as far as it is seen); NaN when fewer than ``centre_min_valid_fraction`` of
    the samples (or none) are valid. The region is sampled on an even grid of at most
    ``centre_samples_per_side`` pixels per side.
    """
    if region_area(region) <= 0 or depth.size == 0:
        return math.nan
    n = config.centre_samples_per_side
    xs = _pixel_samples(region[0], region[2], depth.shape[1], n)
    ys = _pixel_samples(region[1], region[3], depth.shape[0], n)
    if not (len(xs) and len(ys)):
        return math.nan
    samples = depth[np.ix_(ys, xs)].astype(np.float64)
    good = valid_depths(samples, config)
    n_valid = int(good.sum())
    if n_valid == 0 or n_valid < config.centre_min_valid_fraction * samples.size:
        return math.nan
    rows, cols = np.nonzero(good)
    z = samples[rows, cols]
    z0 = config.centre_distance_m
    share = np.maximum((z / z0) ** 2, 1.0)
    if config.centre_corridor:
        half_w, half_h = config.centre_size_m[0] / 2, config.centre_size_m[1] / 2
        x_m = (xs[cols] - camera.cx) * z / camera.fx
        y_m = (ys[rows] - camera.cy) * z / camera.fy
        inside = (z <= z0) | ((np.abs(x_m) <= half_w) & (np.abs(y_m) <= half_h))
        share = np.where(inside, share, 0.0)
    order = np.argsort(z, kind="stable")
    covered = np.cumsum(share[order]) / n_valid
    reached = np.flatnonzero(covered >= config.centre_blocked_fraction)
    return float(z[order][reached[0]]) if len(reached) else math.inf
