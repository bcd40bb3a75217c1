"""Adaptive distance detection based on obstacle attributes (paper 000, Algorithm 2, Fig. 7).

Per box: circles of kind-dependent radii around the box centre, 16 points on each at angles
g·2π/16 plus the centre point; per circle the invalid samples and the outliers are dropped and the rest
averaged; the distance is the mean over the circles. All boxes x circles x 17 points are gathered and
filtered at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uadlib.avoid.config import AvoidanceConfig

N_ANGLES = 16
_ANGLES = np.arange(N_ANGLES) * (2.0 * np.pi / N_ANGLES)
# Rounded so that the exact zeros at multiples of 90 degrees stay zero: cos(pi/2) = 6e-17 would
# otherwise move floor(centre + r·cos) one pixel left whenever the centre is an integer.
_COS = np.round(np.cos(_ANGLES), 12)
_SIN = np.round(np.sin(_ANGLES), 12)
_MAD_TO_SIGMA = 1.4826  # MAD of a normal distribution times this is its standard deviation


@dataclass(frozen=True)
class SamplePoints:
    """The pixels Algorithm 2 reads (the blue points of Fig. 12).

    Attributes:
        u, v: (N, C, 17) int64 pixel column and row; index 0 of the last axis is the box centre, 1-16 the
            circle points at angles g·2π/16, g = 0..15.
        inside: (N, C, 17) whether the point exists (its circle exists and it lies inside the image).
        radii: (N, C) circle radius in pixels, NaN where the kind has fewer circles or the box is invalid.
    """

    u: np.ndarray
    v: np.ndarray
    inside: np.ndarray
    radii: np.ndarray


def as_boxes(boxes: object, what: str = "boxes") -> np.ndarray:
    """(N, 4) float64 (x1, y1, x2, y2) with each pair ordered (an inverted box denotes the same region).

    Non-finite rows stay non-finite; callers treat them as no box.
    """
    arr = np.asarray(boxes, np.float64)
    if arr.size == 0:
        return np.zeros((0, 4))
    if arr.ndim not in (1, 2) or arr.shape[-1] != 4:
        raise ValueError(f"{what} must have shape (N, 4) as (x1, y1, x2, y2), got {arr.shape}")
    arr = arr.reshape(-1, 4)
    with np.errstate(invalid="ignore"):
        return np.stack(
            (
                np.minimum(arr[:, 0], arr[:, 2]),
                np.minimum(arr[:, 1], arr[:, 3]),
                np.maximum(arr[:, 0], arr[:, 2]),
                np.maximum(arr[:, 1], arr[:, 3]),
            ),
            axis=1,
        )


def _kind_indices(kinds: Sequence[str], n: int, config: AvoidanceConfig) -> np.ndarray:
    if isinstance(kinds, str):
        raise ValueError("kinds must be a sequence of strings, one per box, not a single string")
    if len(kinds) != n:
        raise ValueError(f"got {n} boxes but {len(kinds)} kinds")
    order = {kind: i for i, kind in enumerate(config.kinds.names)}
    return np.array([order[config.kind_of(k)] for k in kinds], np.int64)


def circle_radii(boxes: np.ndarray, kind_index: np.ndarray, config: AvoidanceConfig) -> np.ndarray:
    """(N, C) radii in pixels of Algorithm 2: the fixed radii when the kind has them and
    min(W, L) > ``fixed_above_px``, otherwise floor(min(W, L)·radii_k / 100), W and L floored box sides."""
    relative, fixed, has_fixed = config.kinds.tables()
    finite = np.isfinite(boxes).all(1)
    safe = np.where(finite[:, None], boxes, 0.0)
    min_side = np.minimum(np.floor(safe[:, 2] - safe[:, 0]), np.floor(safe[:, 3] - safe[:, 1]))
    use_fixed = has_fixed[kind_index] & (min_side > config.kinds.fixed_above_px)
    scaled = np.floor(min_side[:, None] * relative[kind_index] / 100.0)
    radii = np.where(use_fixed[:, None], fixed[kind_index], scaled)
    return np.where(finite[:, None], radii, np.nan)


def _points(boxes: np.ndarray, radii: np.ndarray, shape: tuple[int, ...]) -> SamplePoints:
    h, w = shape
    finite = np.isfinite(boxes).all(1)
    safe = np.where(finite[:, None], boxes, 0.0)
    cx = (safe[:, 0] + safe[:, 2]) / 2.0
    cy = (safe[:, 1] + safe[:, 3]) / 2.0
    has_circle = np.isfinite(radii)
    r = np.where(has_circle, radii, 0.0)
    # (N, C, 17): the centre first, then the 16 circle points.
    uf = np.concatenate(
        (np.broadcast_to(cx[:, None, None], r.shape + (1,)), cx[:, None, None] + r[..., None] * _COS), axis=2
    )
    vf = np.concatenate(
        (np.broadcast_to(cy[:, None, None], r.shape + (1,)), cy[:, None, None] + r[..., None] * _SIN), axis=2
    )
    uf, vf = np.floor(uf), np.floor(vf)
    inside = has_circle[..., None] & (uf >= 0) & (uf < w) & (vf >= 0) & (vf < h)
    # Cast only what lies inside: a huge coordinate would overflow int64.
    u = np.where(inside, uf, 0).astype(np.int64)
    v = np.where(inside, vf, 0).astype(np.int64)
    return SamplePoints(u=u, v=v, inside=inside, radii=radii)


def as_depth_map(depth: object) -> np.ndarray:
    d = np.asarray(depth)
    if d.ndim != 2:
        raise ValueError(f"depth must be a (H, W) map in metres, got shape {d.shape}")
    if not (np.issubdtype(d.dtype, np.floating) or np.issubdtype(d.dtype, np.integer)):
        raise ValueError(f"depth must hold numbers, got dtype {d.dtype}")
    return d


def sample_points(
    boxes: object, kinds: Sequence[str], shape: tuple[int, int], config: AvoidanceConfig | None = None
) -> SamplePoints:
    """The pixels Algorithm 2 samples for each box in an image of ``shape`` (H, W)."""
    config = config or AvoidanceConfig()
    b = as_boxes(boxes)
    radii = circle_radii(b, _kind_indices(kinds, len(b), config), config)
    return _points(b, radii, (int(shape[0]), int(shape[1])))


def valid_depths(values: np.ndarray, config: AvoidanceConfig) -> np.ndarray:
    """Which depth samples are measurements: in (min_valid_depth_m, max_valid_depth_m].

    NaN and ±inf fail one of the two comparisons (the bounds are finite), so no separate test is needed.
    """
    return (values > config.min_valid_depth_m) & (values <= config.max_valid_depth_m)


def _sorted_median(ordered: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Median of each row's first n entries of an ascending-sorted array (0 where n = 0)."""
    rows = np.arange(len(ordered))
    lo = ordered[rows, np.maximum((n - 1) // 2, 0)]
    hi = ordered[rows, np.maximum(n // 2, 0)]
    return np.where(n > 0, (lo + hi) / 2.0, 0.0)


def filter_outliers(values: np.ndarray, config: AvoidanceConfig) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 2's filter_outliers on every row of ``values`` (M, S) at once.

    A sample is kept when it is valid (:func:`valid_depths`) and within
    max(k·1.4826·MAD, floor·median) of the median of its row's valid samples.

    Returns:
        (keep (M, S) bool, n_valid (M,) valid samples per row before the outlier test).
    """
    valid = valid_depths(values, config)
    n_valid = valid.sum(axis=1)
    clean = np.where(valid, values, 0.0).astype(np.float64)
    median = _sorted_median(np.sort(np.where(valid, clean, np.inf), axis=1), n_valid)
    deviation = np.abs(clean - median[:, None])
    mad = _sorted_median(np.sort(np.where(valid, deviation, np.inf), axis=1), n_valid)
    tolerance = np.maximum(config.outlier_mad_k * _MAD_TO_SIGMA * mad, config.outlier_floor_fraction * median)
    keep = valid & (deviation <= tolerance[:, None])
    return keep, n_valid


def _gather(depth: np.ndarray, points: SamplePoints) -> np.ndarray:
    if depth.size == 0:
        return np.full(points.u.shape, np.nan)
    values = depth[points.v, points.u].astype(np.float64)
    return np.where(points.inside, values, np.nan)


def circle_means(depth: np.ndarray, points: SamplePoints, config: AvoidanceConfig) -> np.ndarray:
    """(N, C) mean of each circle's kept samples; NaN where a circle has fewer than
    ``min_valid_samples`` valid samples or does not exist."""
    values = _gather(depth, points)
    n, c, s = values.shape
    flat = values.reshape(n * c, s)
    keep, n_valid = filter_outliers(flat, config)
    n_keep = keep.sum(axis=1)
    total = np.where(keep, flat, 0.0).sum(axis=1)
    ok = (n_valid >= config.min_valid_samples) & (n_keep > 0)
    means = np.divide(total, n_keep, out=np.full(n * c, np.nan), where=ok)
    return means.reshape(n, c)


def adaptive_distances(
    boxes: object, kinds: Sequence[str], depth: object, config: AvoidanceConfig | None = None
) -> np.ndarray:
    """Algorithm 2 for many boxes: (N,) float64 distances in the depth map's unit (metres), NaN where no
    circle had enough valid samples (or the box is non-finite or outside the image).

    Args:
        boxes: (N, 4) boxes (x1, y1, x2, y2) in the depth map's pixels.
        kinds: N kinds ("pole", "tree", "person", "car") or detector class names, resolved through
            ``config.kind_of``.
        depth: (H, W) depth along the optical axis; NaN, inf, values <= min_valid_depth_m or above
            max_valid_depth_m are invalid.
        config: thresholds and the kinds table (defaults: ``AvoidanceConfig()``).
    """
    config = config or AvoidanceConfig()
    d = as_depth_map(depth)
    points = sample_points(boxes, kinds, d.shape, config)
    means = circle_means(d, points, config)
    ok = np.isfinite(means)
    count = ok.sum(axis=1)
    total = np.where(ok, means, 0.0).sum(axis=1)
    return np.divide(total, count, out=np.full(len(means), np.nan), where=count > 0)


def adaptive_distance(box_xyxy: object, kind: str, depth: object, config: AvoidanceConfig | None = None) -> float:
    """Algorithm 2 for one box (x1, y1, x2, y2): its distance in metres, NaN when nothing valid was found."""
    box = np.asarray(box_xyxy, np.float64)
    if box.shape != (4,):
        raise ValueError(f"box_xyxy must be 4 numbers (x1, y1, x2, y2), got shape {box.shape}")
    return float(adaptive_distances(box[None], [kind], depth, config)[0])
