"""Algorithm 2 (adaptive distance detection) against a per-box, per-point reference and hand-made depth maps."""

import math

import numpy as np
import pytest

from uadlib.avoid import (
    AvoidanceConfig,
    ObstacleKinds,
    adaptive_distance,
    adaptive_distances,
    circle_radii,
    filter_outliers,
    sample_points,
)

CONFIG = AvoidanceConfig()


def reference_filter(values, cfg):
    """filter_outliers written out for one list of samples."""
    valid = [x for x in values if math.isfinite(x) and cfg.min_valid_depth_m < x <= cfg.max_valid_depth_m]
    if not valid:
        return [], 0
    med = float(np.median(valid))
    mad = float(np.median([abs(x - med) for x in valid]))
    tol = max(cfg.outlier_mad_k * 1.4826 * mad, cfg.outlier_floor_fraction * med)
    return [x for x in valid if abs(x - med) <= tol], len(valid)


def reference_distance(box, kind, depth, cfg=CONFIG):
    """Algorithm 2 as its pseudo-code reads, one circle and one point at a time."""
    x1, y1, x2, y2 = box
    x1, x2 = min(x1, x2), max(x1, x2)
    y1, y2 = min(y1, y2), max(y1, y2)
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    width, length = math.floor(x2 - x1), math.floor(y2 - y1)
    kind = cfg.kind_of(kind)
    if kind in cfg.kinds.fixed_radii_px and min(width, length) > cfg.kinds.fixed_above_px:
        radii = cfg.kinds.fixed_radii_px[kind]
    else:
        radii = [math.floor(math.floor(min(width, length) * r) / 100) for r in cfg.kinds.relative_radii[kind]]
    h, w = depth.shape

    def at(u, v):
        return float(depth[v, u]) if 0 <= u < w and 0 <= v < h else math.nan

    distances = []
    for radius in radii:
        samples = [at(math.floor(cx), math.floor(cy))]
        for g in range(16):
            angle = g * 2 * math.pi / 16
            u = math.floor(cx + radius * round(math.cos(angle), 12))
            v = math.floor(cy + radius * round(math.sin(angle), 12))
            samples.append(at(u, v))
        kept, n_valid = reference_filter(samples, cfg)
        if n_valid >= cfg.min_valid_samples and kept:
            distances.append(sum(kept) / len(kept))
    return sum(distances) / len(distances) if distances else math.nan


def _noisy_depth(rng, shape=(120, 160)):
    depth = rng.uniform(2.0, 30.0, shape)
    bad = rng.random(shape)
    depth[bad < 0.05] = np.nan
    depth[(bad >= 0.05) & (bad < 0.08)] = 0.0
    depth[(bad >= 0.08) & (bad < 0.10)] = -3.0
    depth[(bad >= 0.10) & (bad < 0.12)] = 1e4
    depth[(bad >= 0.12) & (bad < 0.13)] = np.inf
    return depth


def test_matches_the_per_point_reference():
    rng = np.random.default_rng(1)
    depth = _noisy_depth(rng)
    boxes = np.array(
        [
            [10.2, 5.5, 40.7, 30.1],
            [0, 0, 159, 119],  # a big tree box: fixed radii
            [50, 40, 58, 52],  # small: radii floor to 0-1 px
            [140, 90, 175, 130],  # partly outside: points outside are dropped
            [80.5, 10.25, 20.5, 110.75],  # inverted in x
            [60, 60, 60, 60],  # zero size: the centre pixel only
        ]
    )
    for kind in ("pole", "tree", "person", "car", "obstacle"):
        kinds = [kind] * len(boxes)
        got = adaptive_distances(boxes, kinds, depth)
        want = [reference_distance(b, kind, depth) for b in boxes]
        np.testing.assert_allclose(got, want, rtol=1e-12, equal_nan=True)


def test_smooth_depth_gives_the_samples_mean():
    depth = np.full((200, 200), 7.25)
    for kind in ("pole", "tree", "person", "car"):
        assert adaptive_distance([40, 30, 160, 170], kind, depth) == pytest.approx(7.25)


def test_outliers_and_invalid_pixels_do_not_move_the_estimate():
    depth = np.full((200, 200), 5.0)
    box = [50, 50, 150, 150]  # centre (100, 100), car radii 5, 10, 20, 30 px
    # Points on the 10 px circle: one far, one near outlier, plus invalid values elsewhere.
    depth[100, 110] = 40.0
    depth[90, 100] = 0.3
    depth[100, 120] = np.nan
    depth[100, 80] = 0.0
    depth[130, 100] = -1.0
    depth[70, 100] = 1e4
    assert adaptive_distance(box, "car", depth) == pytest.approx(5.0)


def test_tree_radii_fixed_above_100_px_and_scaled_below():
    boxes = np.array([[0, 0, 101, 300], [0, 0, 100, 300], [0, 0, 50, 300], [0, 0, 400, 250]], float)
    tree = list(CONFIG.kinds.names).index("tree")
    radii = circle_radii(boxes, np.full(4, tree), CONFIG)
    np.testing.assert_array_equal(radii[0], [4, 8, 16, 20])  # 101 > 100: the fixed pixel radii
    np.testing.assert_array_equal(radii[1], [4, 8, 16, 20])  # 100 = 100: scaled, floor(100·r/100) = r
    np.testing.assert_array_equal(radii[2], [2, 4, 8, 10])  # floor(50·[4, 8, 16, 20]/100)
    np.testing.assert_array_equal(radii[3], [4, 8, 16, 20])
    car = list(CONFIG.kinds.names).index("car")
    np.testing.assert_array_equal(circle_radii(boxes[3:], np.array([car]), CONFIG)[0], [12, 25, 50, 75])


def test_floored_box_sides_set_the_radii():
    # W = floor(57.9) = 57, L = 200: pole radii floor(57·[4, 8, 12, 16]/100) = [2, 4, 6, 9].
    pole = list(CONFIG.kinds.names).index("pole")
    radii = circle_radii(np.array([[10.0, 0.0, 67.9, 200.0]]), np.array([pole]), CONFIG)
    np.testing.assert_array_equal(radii[0], [2, 4, 6, 9])


def test_sample_points_are_the_centre_and_16_points_per_circle():
    pts = sample_points([[100, 100, 200, 200]], ["car"], (400, 400))
    assert pts.u.shape == (1, 4, 17)
    # Centre (150, 150); first circle r = 5: g = 0 is (155, 150), g = 4 (90°) is (150, 155), g = 8 is (145, 150).
    assert (pts.u[0, 0, 0], pts.v[0, 0, 0]) == (150, 150)
    assert (pts.u[0, 0, 1], pts.v[0, 0, 1]) == (155, 150)
    assert (pts.u[0, 0, 5], pts.v[0, 0, 5]) == (150, 155)
    assert (pts.u[0, 0, 9], pts.v[0, 0, 9]) == (145, 150)
    # g = 2 (45°) on r = 30: floor(150 + 30·0.7071) = 171.
    assert (pts.u[0, 3, 3], pts.v[0, 3, 3]) == (171, 171)
    assert pts.inside.all()


def test_points_outside_the_image_are_dropped():
    depth = np.full((100, 100), 3.0)
    # Centre at (99, 50): the right half of every circle lies outside.
    pts = sample_points([[80, 20, 118, 80]], ["car"], depth.shape)
    assert not pts.inside[0, :, 1].any() and pts.inside[0, :, 9].all()
    assert adaptive_distance([80, 20, 118, 80], "car", depth) == pytest.approx(3.0)
    # Entirely outside: nothing valid.
    assert math.isnan(adaptive_distance([200, 200, 260, 260], "car", depth))
    assert math.isnan(adaptive_distance([-60, -60, -10, -10], "car", depth))


def test_too_few_valid_samples_gives_nan():
    depth = np.full((100, 100), np.nan)
    assert math.isnan(adaptive_distance([20, 20, 80, 80], "person", depth))
    # A single valid pixel under the centre: each circle has 1 valid sample < min_valid_samples.
    depth[50, 50] = 4.0
    assert math.isnan(adaptive_distance([20, 20, 80, 80], "person", depth))
    loose = AvoidanceConfig(min_valid_samples=1)
    assert adaptive_distance([20, 20, 80, 80], "person", depth, loose) == pytest.approx(4.0)


def test_circles_without_enough_samples_are_left_out_of_the_mean():
    depth = np.full((200, 200), np.nan)
    # Only a disc of radius 6 around the centre (100, 100) is measured.
    yy, xx = np.mgrid[0:200, 0:200]
    depth[(xx - 100) ** 2 + (yy - 100) ** 2 <= 36] = 2.0
    depth[(xx - 100) ** 2 + (yy - 100) ** 2 <= 4] = 1.0
    # car radii on a 100 px box: 5, 10, 20, 30. Circle 1 (r = 5): centre 1.0 and 16 samples at 2.0 -> the
    # outlier rule drops the centre (MAD 0, tolerance 1 % of 2.0) -> 2.0. The other circles have 1 valid sample.
    assert adaptive_distance([50, 50, 150, 150], "car", depth) == pytest.approx(2.0)


def test_nan_boxes_give_nan_and_empty_input_gives_empty():
    depth = np.full((50, 50), 5.0)
    got = adaptive_distances([[np.nan, 0, 10, 10], [0, 0, np.inf, 10], [10, 10, 30, 30]], ["pole"] * 3, depth)
    assert np.isnan(got[:2]).all() and got[2] == pytest.approx(5.0)
    assert adaptive_distances(np.zeros((0, 4)), [], depth).shape == (0,)
    assert math.isnan(adaptive_distance([0, 0, 10, 10], "pole", np.zeros((0, 0))))


def test_class_names_resolve_to_kinds():
    cfg = AvoidanceConfig()
    assert cfg.kind_of("Pedestrian") == "person"
    assert cfg.kind_of("truck") == "car"
    assert cfg.kind_of("tree") == "tree"
    assert cfg.kind_of("obstacle") == cfg.default_kind == "pole"
    assert cfg.kind_of("something-new") == "pole"
    other = AvoidanceConfig(default_kind="car", class_kinds={"Lamp Post": "pole"})
    assert other.kind_of("lamp post") == "pole" and other.kind_of("obstacle") == "car"
    # On a bowl the circle means grow with r², so the kinds' radii give different distances.
    yy, xx = np.mgrid[0:200, 0:200]
    depth = 4.0 + 1e-3 * ((xx - 100.0) ** 2 + (yy - 100.0) ** 2)
    box = [40, 40, 160, 160]
    assert adaptive_distance(box, "pole", depth) != pytest.approx(adaptive_distance(box, "car", depth))
    assert adaptive_distance(box, "obstacle", depth) == adaptive_distance(box, "pole", depth)
    assert adaptive_distance(box, "obstacle", depth, other) == adaptive_distance(box, "car", depth)


def test_filter_outliers_rows():
    cfg = AvoidanceConfig()
    rows = np.array(
        [
            [5.0, 5.1, 4.9, 5.0, 50.0, np.nan],  # 50 is an outlier, NaN invalid
            [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
            [np.nan, 0.0, -1.0, 1e4, np.inf, 0.05],  # nothing valid (0.05 <= min_valid_depth_m)
        ]
    )
    keep, n_valid = filter_outliers(rows, cfg)
    np.testing.assert_array_equal(n_valid, [5, 6, 0])
    np.testing.assert_array_equal(keep[0], [True, True, True, True, False, False])
    assert keep[1].all() and not keep[2].any()


def test_custom_kinds_table():
    kinds = ObstacleKinds(relative_radii={"pole": (10.0,), "drone": (5.0, 25.0)}, fixed_radii_px={})
    cfg = AvoidanceConfig(kinds=kinds, class_kinds={"uav": "drone"})
    depth = np.full((100, 100), 6.0)
    assert adaptive_distance([20, 20, 80, 80], "uav", depth, cfg) == pytest.approx(6.0)
    pts = sample_points([[20, 20, 80, 80], [20, 20, 80, 80]], ["uav", "pole"], depth.shape, cfg)
    np.testing.assert_array_equal(pts.radii[0], [3, 15])
    assert pts.radii[1, 0] == 6 and np.isnan(pts.radii[1, 1]) and not pts.inside[1, 1].any()


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda d: adaptive_distances(np.zeros((2, 3)), ["pole", "pole"], d), "shape"),
        (lambda d: adaptive_distances(np.zeros((2, 4)), ["pole"], d), "2 boxes but 1 kinds"),
        (lambda d: adaptive_distances(np.zeros((1, 4)), "pole", d), "sequence"),
        (lambda d: adaptive_distance([0, 0, 1], "pole", d), "4 numbers"),
        (lambda d: adaptive_distance([0, 0, 1, 1], "pole", d[None]), "(H, W)"),
    ],
)
def test_bad_input_raises_a_clear_error(call, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        call(np.ones((10, 10)))
