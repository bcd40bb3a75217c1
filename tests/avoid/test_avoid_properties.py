"""Property tests: any boxes, any depth map, any image size and camera give a valid Command, never an exception."""

import json
import math
from dataclasses import dataclass

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uadlib.avoid import (
    ACTIONS,
    MODES,
    AvoidanceConfig,
    AvoidancePlanner,
    PinholeCamera,
    adaptive_distance,
    adaptive_distances,
)

CONFIG = AvoidanceConfig()
SPECIAL = [np.nan, np.inf, -np.inf, 0.0, -0.0, -5.0, 1e4, 1e30, 1e-30, 3.0]
KINDS = ["pole", "tree", "person", "car", "obstacle", "Pedestrian", "unknown thing", ""]


@dataclass
class Det:
    xyxy: tuple
    name: str


coordinate = st.one_of(
    st.floats(-200, 900, allow_nan=False),
    st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1e12, -1e12]),
)
box = st.tuples(coordinate, coordinate, coordinate, coordinate)


@st.composite
def depth_maps(draw):
    h = draw(st.integers(0, 48))
    w = draw(st.integers(0, 64))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    base = rng.uniform(draw(st.floats(0.2, 20)), draw(st.floats(20, 120)), (h, w))
    corrupt = rng.random((h, w)) < draw(st.floats(0, 1))
    base[corrupt] = rng.choice(SPECIAL, size=int(corrupt.sum()))
    dtype = draw(st.sampled_from([np.float32, np.float64]))
    with np.errstate(over="ignore"):
        return base.astype(dtype)


cameras = st.builds(
    PinholeCamera,
    fx=st.floats(1.0, 5000.0),
    fy=st.floats(1.0, 5000.0),
    cx=st.floats(-500.0, 1500.0),
    cy=st.floats(-500.0, 1500.0),
)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    boxes=st.lists(box, max_size=8),
    names=st.lists(st.sampled_from(KINDS), min_size=8, max_size=8),
    depth=depth_maps(),
    camera=cameras,
    mode=st.sampled_from(MODES),
)
def test_any_frame_gives_a_valid_command(boxes, names, depth, camera, mode):
    dets = [Det(b, n) for b, n in zip(boxes, names)]
    cmd = AvoidancePlanner(camera, AvoidanceConfig(mode=mode)).step(dets, depth)
    assert cmd.action in ACTIONS
    assert len(cmd.distances) == len(cmd.overlaps) == len(dets)
    for d in cmd.distances:
        assert math.isnan(d) or CONFIG.min_valid_depth_m < d <= CONFIG.max_valid_depth_m
    assert all(0.0 <= s <= 1.0 for s in cmd.overlaps)
    if cmd.action == "continue" and mode == "robust":  # never continue without a valid depth behind it
        assert cmd.distance_m > CONFIG.slow_distance_m  # NaN fails this; +inf is a corridor clear as far as seen
    if cmd.action == "avoid":
        h, w = depth.shape
        x1, y1, x2, y2 = cmd.safe_area
        assert 0 <= x1 < x2 <= w and 0 <= y1 < y2 <= h
        assert math.isfinite(cmd.yaw_change_rad) and math.isfinite(cmd.height_change_m) and cmd.forward_m > 0
        assert abs(cmd.yaw_change_rad) < math.pi / 2
    else:
        assert cmd.yaw_change_rad == cmd.height_change_m == cmd.forward_m == 0.0 and cmd.safe_area is None
    json.dumps(cmd.to_dict(), allow_nan=False)


@settings(max_examples=80, deadline=None)
@given(boxes=st.lists(box, min_size=1, max_size=6), depth=depth_maps(), kind=st.sampled_from(KINDS))
def test_distances_lie_within_the_valid_depths_and_match_single_calls(boxes, depth, kind):
    got = adaptive_distances(np.array(boxes), [kind] * len(boxes), depth)
    singles = [adaptive_distance(b, kind, depth) for b in boxes]
    np.testing.assert_array_equal(got, singles)
    with np.errstate(invalid="ignore"):
        valid = depth[np.isfinite(depth) & (depth > CONFIG.min_valid_depth_m) & (depth <= CONFIG.max_valid_depth_m)]
    for d in got:
        assert math.isnan(d) or valid.min() - 1e-9 <= d <= valid.max() + 1e-9


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(0, 25),
    fill=st.sampled_from([np.nan, 0.0, -1.0, np.inf, 1e4, 2.0, 8.0, 25.0]),
)
def test_full_size_frames_with_uniform_or_broken_depth(seed, n, fill):
    rng = np.random.default_rng(seed)
    depth = np.full((480, 640), fill, np.float32)
    xy = rng.uniform(-50, 700, (n, 2))
    wh = rng.uniform(0, 300, (n, 2))
    dets = [Det((x, y, x + a, y + b), "obstacle") for (x, y), (a, b) in zip(xy, wh)]
    cmd = AvoidancePlanner(PinholeCamera(700, 700, 320, 240)).step(dets, depth)
    if not (math.isfinite(fill) and CONFIG.min_valid_depth_m < fill <= CONFIG.max_valid_depth_m):
        assert cmd.action == CONFIG.blind_action
    elif fill <= CONFIG.hover_distance_m:
        assert cmd.action == "hover_rotate"
    elif fill <= CONFIG.slow_distance_m:
        assert cmd.action == "slow"  # 8 m: ranged obstacles and the centre depth all say slow
    else:
        assert cmd.action == "continue"
