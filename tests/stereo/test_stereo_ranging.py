"""Target distance and position from a depth map and detection boxes."""

import numpy as np
import pytest

from uadlib.stereo import SGBMConfig, box_depths, compute_disparity, depth_from_disparity, range_boxes
from uadlib.worlds.stereo_scenes import FrontoParallelBox, render_rectified_pair


def naive_box_depth(depth, box, fraction, min_valid_fraction):
    """Reference written from the definition, one box and one pixel at a time."""
    x1, y1, x2, y2 = box
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    hw, hh = (x2 - x1) * fraction / 2, (y2 - y1) * fraction / 2
    vals, total = [], 0
    for v in range(depth.shape[0]):
        for u in range(depth.shape[1]):
            if cx - hw <= u + 0.0 <= cx + hw and cy - hh <= v <= cy + hh:
                total += 1
                if np.isfinite(depth[v, u]) and depth[v, u] > 0:
                    vals.append(depth[v, u])
    if total == 0:
        # Documented rule: a window thinner than a pixel samples the pixel under the box centre.
        d = depth[int(np.round(cy)), int(np.round(cx))]
        total, vals = 1, ([d] if np.isfinite(d) and d > 0 else [])
    if not vals or len(vals) < min_valid_fraction * total:
        return np.nan
    return float(np.median(vals))


def test_matches_naive_reference():
    rng = np.random.default_rng(0)
    depth = rng.uniform(2, 30, (60, 80)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.3] = np.nan
    boxes = np.array([[10.2, 5.5, 40.7, 30.1], [0, 0, 79, 59], [50, 40, 58, 52], [33, 20, 34, 21]])
    got, n_valid, n_samples = box_depths(depth, boxes, central_fraction=0.5, min_valid_fraction=0.2)
    want = [naive_box_depth(depth, b, 0.5, 0.2) for b in boxes]
    assert np.allclose(got, want, equal_nan=True)
    assert np.all(n_valid <= n_samples)


def test_median_ignores_background_and_outliers():
    depth = np.full((100, 100), 40.0, np.float32)  # background
    depth[30:70, 30:70] = 8.0  # target
    depth[45:50, 45:50] = 0.5  # an outlier blob on the target
    depth[52:55, 30:70] = np.nan  # a hole
    z, _, _ = box_depths(depth, np.array([[25, 25, 75, 75]]), central_fraction=0.6)
    assert z[0] == 8.0


def test_too_few_valid_gives_nan_and_empty_input():
    depth = np.full((50, 50), np.nan, np.float32)
    depth[0, 0] = 3.0
    z, n_valid, _ = box_depths(depth, np.array([[0, 0, 49, 49]]), central_fraction=1.0)
    assert np.isnan(z[0]) and n_valid[0] == 1
    z, _, _ = box_depths(depth, np.zeros((0, 4)))
    assert z.shape == (0,)


def test_large_box_is_subsampled():
    depth = np.arange(400 * 400, dtype=np.float32).reshape(400, 400) % 7 + 1
    z, _, n_samples = box_depths(depth, np.array([[0, 0, 400, 400]]), central_fraction=1.0, max_samples=32)
    assert n_samples[0] == 32 * 32 and 1 <= z[0] <= 7


def test_bad_inputs():
    with pytest.raises(ValueError, match="central_fraction"):
        box_depths(np.ones((5, 5)), np.array([[0, 0, 4, 4]]), central_fraction=0)
    with pytest.raises(ValueError, match="non-finite"):
        box_depths(np.ones((5, 5)), np.array([[0, 0, np.nan, 4]]))
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        box_depths(np.ones(5), np.array([[0, 0, 4, 4]]))


def test_range_boxes_on_rendered_pair():
    """A car-sized target 1.3 m right of the axis at 6.2 m: distance and position from SGBM depth."""
    f, B, size, pp = 700.0, 0.12, (640, 400), (320.0, 200.0)
    box3d = FrontoParallelBox(z=6.2, x_range=(0.4, 2.2), y_range=(-0.6, 0.8))
    left, right, _ = render_rectified_pair(f, pp, B, size, 25.0, (box3d,), seed=1)
    depth = depth_from_disparity(compute_disparity(left, right, SGBMConfig(num_disparities=32)), f, B)
    # Detection box: the target's projection, padded by 10 px of background on every side.
    u = pp[0] + f * np.array(box3d.x_range) / box3d.z
    v = pp[1] + f * np.array(box3d.y_range) / box3d.z
    box = np.array([[u[0] - 10, v[0] - 10, u[1] + 10, v[1] + 10]])
    r = range_boxes(depth, box, f, pp)
    true_pos = np.array([np.mean(box3d.x_range), np.mean(box3d.y_range), box3d.z])
    # Disparity 13.5 px ± 0.3 px -> 2.2 % depth tolerance.
    assert abs(r.depth[0] - box3d.z) / box3d.z < 0.022
    assert np.allclose(r.position[0], true_pos, rtol=0.03, atol=0.03)
    assert np.isclose(r.distance[0], np.linalg.norm(r.position[0]))
