"""Algorithm 1: the centre region, S, the distance bands and their edges, the safe area and Eqs. 11-15."""

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from uadlib.avoid import (
    AvoidanceConfig,
    AvoidancePlanner,
    Command,
    PinholeCamera,
    centre_depth,
    centre_region,
    manoeuvre,
    overlap_ratios,
)
from uadlib.runtime.results import Detection
from uadlib.stereo import CameraCalibration

CAMERA = PinholeCamera(700.0, 700.0, 320.0, 240.0)
H, W = 480, 640
FAR = 50.0
# Centre region: (1 + 0.5) m x (1 + 0.2) m at 3 m -> 350 x 280 px around (320, 240).
REGION = (145.0, 100.0, 495.0, 380.0)


@dataclass
class Det:
    xyxy: tuple
    name: str


def scene(*obstacles, background=FAR):
    """Depth map with each obstacle's box filled with its depth; detections for them."""
    depth = np.full((H, W), background, np.float32)
    dets = []
    for box, name, d in obstacles:
        x1, y1, x2, y2 = box
        depth[int(y1) : int(math.ceil(y2)), int(x1) : int(math.ceil(x2))] = d
        dets.append(Det(box, name))
    return dets, depth


def test_centre_region_is_the_projected_square_grown_by_the_drone():
    assert centre_region(CAMERA, (H, W), AvoidanceConfig()) == REGION
    # No drone size: the bare 1 m square at 3 m, 700/3 px per side.
    bare = centre_region(CAMERA, (H, W), AvoidanceConfig(drone_width_m=0.0, drone_height_m=0.0))
    assert bare == pytest.approx((320 - 350 / 3, 240 - 350 / 3, 320 + 350 / 3, 240 + 350 / 3))
    # Clipped to the image.
    assert centre_region(CAMERA, (100, 200), AvoidanceConfig()) == (145.0, 100.0, 200.0, 100.0)


def test_overlap_is_the_share_of_the_centre_region_covered():
    boxes = np.array([[145, 100, 495, 380], [0, 0, 640, 480], [145, 100, 180, 380], [0, 0, 100, 100], [0, 0, 200, 200]])
    s = overlap_ratios(boxes, REGION)
    np.testing.assert_allclose(s, [1.0, 1.0, 0.1, 0.0, 55 * 100 / 98000])
    assert overlap_ratios([[np.nan, 0, 10, 10]], REGION)[0] == 0.0
    assert overlap_ratios([[0, 0, 10, 10]], (5.0, 5.0, 5.0, 9.0))[0] == 0.0


@pytest.mark.parametrize(
    "d, action",
    [
        (2.0, "hover_rotate"),
        (3.0, "hover_rotate"),
        (3.01, "avoid"),
        (6.0, "avoid"),
        (6.01, "slow"),
        (10.0, "slow"),
        (10.01, "continue"),
        (30.0, "continue"),
    ],
)
def test_obstacle_bands_and_their_edges(d, action):
    planner = AvoidancePlanner(CAMERA)
    # Off to the right, so that even at 3.01 m (349 px needed) the free band on the left fits the drone.
    dets, depth = scene(((430, 0, 500, 480), "pole", d))
    cmd = planner.step(dets, depth)
    assert cmd.action == action, cmd.reason
    assert cmd.distance_m == pytest.approx(d, rel=1e-6) and cmd.obstacle_index == 0
    assert cmd.overlap == pytest.approx(65 * 280 / 98000)
    if action != "avoid":
        assert cmd.yaw_change_rad == cmd.height_change_m == cmd.forward_m == 0.0 and cmd.safe_area is None


def test_overlap_of_exactly_ten_percent_does_not_decide():
    planner = AvoidancePlanner(CAMERA)
    dets, depth = scene(((145, 100, 180, 380), "pole", 8.0))  # S = 35·280 / 98000 = 0.1 exactly
    cmd = planner.step(dets, depth)
    assert cmd.overlap == 0.1 and cmd.obstacle_index is None
    assert cmd.action == "continue" and cmd.distance_m == FAR  # the pole is 1.6-2 m off the axis: D is the background
    dets, depth = scene(((145, 100, 181, 380), "pole", 8.0))  # S = 36·280 / 98000 > 0.1
    cmd = planner.step(dets, depth)
    assert cmd.action == "slow" and cmd.obstacle_index == 0 and cmd.distance_m == 8.0


def test_centre_depth_bands_and_edges_without_obstacles():
    planner = AvoidancePlanner(CAMERA)
    for d, action in ((2.5, "hover_rotate"), (3.0, "hover_rotate"), (3.01, "slow"), (10.0, "slow"), (10.5, "continue")):
        cmd = planner.step([], np.full((H, W), d))
        assert cmd.action == action and cmd.distance_m == pytest.approx(d) and cmd.obstacle_index is None


def reference_centre_depth(depth, camera=CAMERA):
    """D sample by sample: walk the valid samples from near to far adding the corridor share each covers."""
    cols = 145 + ((np.arange(48) + 0.5) * 350 / 48).astype(int)  # the 48 x 48 grid over REGION
    rows = 100 + ((np.arange(48) + 0.5) * 280 / 48).astype(int)
    valid = []
    for v in rows:
        for u in cols:
            z = float(depth[v, u])
            if 0.1 < z <= 100.0:  # min_valid_depth_m, max_valid_depth_m
                x_m, y_m = (u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy
                inside = z <= 3.0 or (abs(x_m) <= 0.75 and abs(y_m) <= 0.6)
                valid.append((z, max((z / 3.0) ** 2, 1.0) if inside else 0.0))
    if len(valid) < 0.05 * 48 * 48:
        return math.nan
    covered = 0.0
    for z, share in sorted(valid, key=lambda p: p[0]):
        covered += share / len(valid)
        if covered >= 0.1:
            return z
    return math.inf


def test_centre_depth_is_where_a_tenth_of_the_corridor_is_covered():
    cfg = AvoidanceConfig()
    depth = np.full((H, W), 20.0)
    depth[:, 145:215] = 2.5  # the left 20 % of the region: an undetected wall corner within 3 m
    depth[::7, ::5] = np.nan  # invalid pixels are left out
    assert centre_depth(depth, REGION, CAMERA, cfg) == 2.5 == reference_centre_depth(depth)
    cmd = AvoidancePlanner(CAMERA).step([], depth)
    assert cmd.action == "hover_rotate" and cmd.centre_depth_m == 2.5
    # 6 % of the region at 2.5 m (stray matches, a branch): under a tenth, the 20 m background decides.
    depth[:, 145:166] = 2.5
    depth[:, 166:215] = 20.0
    assert centre_depth(depth, REGION, CAMERA, cfg) == 20.0 == reference_centre_depth(depth)
    # A wall 8 m ahead covers the corridor with the few pixels near the image centre (8 m: ±66 x ±53 px).
    rng = np.random.default_rng(0)
    depth = rng.uniform(30.0, 40.0, (H, W))
    depth[240 - 60 : 240 + 60, 320 - 70 : 320 + 70] = rng.uniform(8.0, 8.5, (120, 140))
    d = centre_depth(depth, REGION, CAMERA, cfg)
    assert 8.0 <= d <= 8.5 and d == reference_centre_depth(depth)
    assert AvoidancePlanner(CAMERA).step([], depth).action == "slow"


@pytest.mark.parametrize("altitude, action", [(1.5, "continue"), (0.5, "hover_rotate"), (0.55, "slow")])
def test_the_ground_blocks_the_corridor_only_when_flying_low(altitude, action):
    # Flat ground below the camera: depth altitude·f/(v - cy) below the horizon, sky (NaN) above.
    v = np.arange(H, dtype=float)[:, None]
    with np.errstate(divide="ignore"):
        ground = np.where(v > 240.5, altitude * 700.0 / (v - 240.0), np.nan)
    depth = np.broadcast_to(ground, (H, W)).copy()
    d = centre_depth(depth, REGION, CAMERA, AvoidanceConfig())
    assert d == reference_centre_depth(depth) or (math.isinf(d) and math.isinf(reference_centre_depth(depth)))
    cmd = AvoidancePlanner(CAMERA).step([], depth)
    assert cmd.action == action, cmd.reason
    # Without the corridor the ground 7.5 m ahead at the region's bottom edge would slow the drone down.
    plain = AvoidancePlanner(CAMERA, AvoidanceConfig(centre_corridor=False)).step([], depth)
    assert plain.action != "continue"


@pytest.mark.parametrize("near, action", [(6.5, "slow"), (2.5, "hover_rotate")])
def test_nearest_overlapping_obstacle_decides(near, action):
    planner = AvoidancePlanner(CAMERA)
    dets, depth = scene(
        ((150, 100, 250, 380), "tree", 9.0),
        ((300, 150, 420, 330), "car", near),
        ((470, 350, 520, 400), "person", 1.5),  # nearest, but covers 25·30 px of the region: S < 10 %
    )
    cmd = planner.step(dets, depth)
    assert cmd.obstacle_index == 1 and cmd.action == action and cmd.distance_m == pytest.approx(near)
    np.testing.assert_allclose(cmd.distances, [9.0, near, 1.5])
    assert cmd.overlaps[2] < 0.1 < cmd.overlaps[0]


def test_avoid_turns_towards_the_larger_free_band():
    planner = AvoidancePlanner(CAMERA)
    dets, depth = scene(((300, 0, 380, 480), "pole", 5.0))
    cmd = planner.step(dets, depth)
    # Cells of 16 px: the box touches columns 18-23 (288-384 px); free: 0-288 px and 384-640 px.
    assert cmd.action == "avoid" and cmd.safe_area == (0.0, 0.0, 288.0, 480.0) and cmd.safe_centre == (144.0, 240.0)
    assert cmd.yaw_change_rad == pytest.approx(-0.2463227483389765)  # arctan(-176 / 700): turn left
    assert cmd.height_change_m == pytest.approx(0.0)
    assert cmd.forward_m == pytest.approx(5.155619086323709)  # 5 / cos(Δβ)


def test_avoid_rises_over_a_low_obstacle():
    planner = AvoidancePlanner(CAMERA)
    dets, depth = scene(((0, 200, 640, 480), "car", 5.0))
    cmd = planner.step(dets, depth)
    # Box from y = 200 touches the cell row 192-208: the free area is rows 0-192, its centre (320, 96).
    assert cmd.action == "avoid" and cmd.safe_area == (0.0, 0.0, 640.0, 192.0)
    assert cmd.yaw_change_rad == 0.0
    assert cmd.height_change_m == pytest.approx(-1.0285714285714285)  # 5·(96 - 240)/700 < 0: rise
    assert cmd.forward_m == pytest.approx(5.0)


def test_avoid_without_room_for_the_drone_hovers():
    planner = AvoidancePlanner(CAMERA)
    # At 4 m the drone needs 700·1.2/4 = 210 px of height; above the car only 192 px are free.
    dets, depth = scene(((0, 200, 640, 480), "car", 4.0))
    cmd = planner.step(dets, depth)
    assert cmd.action == "hover_rotate" and "no free area" in cmd.reason and cmd.safe_area is None
    # Everything near: no free cell at all.
    dets, depth = scene(((300, 0, 380, 480), "pole", 5.0), background=5.5)
    assert planner.step(dets, depth).action == "hover_rotate"


def test_undetected_near_surfaces_are_occupied():
    planner = AvoidancePlanner(CAMERA)
    dets, depth = scene(((300, 0, 380, 480), "pole", 5.0))
    depth[:, :288] = 4.0  # a wall on the left, closer than occupied_depth_m: the right band is left
    cmd = planner.step(dets, depth)
    assert cmd.safe_area == (384.0, 0.0, 640.0, 480.0) and cmd.yaw_change_rad > 0  # turn right


def test_blind_frames_never_continue():
    nan = np.full((H, W), np.nan)
    cmd = AvoidancePlanner(CAMERA).step([], nan)
    assert cmd.action == "hover_rotate" and math.isnan(cmd.distance_m) and "no valid depth" in cmd.reason
    assert AvoidancePlanner(CAMERA, AvoidanceConfig(blind_action="slow")).step([], nan).action == "slow"
    # Too few valid pixels is the same as none.
    sparse = nan.copy()
    sparse[240, 320] = 20.0
    assert AvoidancePlanner(CAMERA).step([], sparse).action == "hover_rotate"


def test_an_overlapping_obstacle_without_depth_is_at_least_slow():
    planner = AvoidancePlanner(CAMERA)
    dets, depth = scene(((250, 150, 390, 330), "person", np.nan))
    cmd = planner.step(dets, depth)
    assert math.isnan(cmd.distances[0])
    assert cmd.action == "slow" and cmd.obstacle_index == 0
    assert cmd.distance_m == math.inf  # the corridor behind the person (50 m: ±10 px) is all NaN: D sees nothing
    # A near centre depth still wins over "slow".
    dets, depth = scene(((250, 150, 390, 330), "person", np.nan), background=2.0)
    assert planner.step(dets, depth).action == "hover_rotate"
    # A ranged obstacle that is more urgent decides.
    dets, depth = scene(((250, 150, 390, 330), "person", np.nan), ((150, 100, 250, 380), "tree", 2.0))
    cmd = planner.step(dets, depth)
    assert cmd.action == "hover_rotate" and cmd.obstacle_index == 1 and cmd.distance_m == 2.0
    assert cmd.centre_depth_m == 2.0  # D was needed for the unranged person and is reported too


def test_detections_from_the_runtime_and_camera_sources():
    dets, depth = scene(((300, 0, 380, 480), "pole", 8.0))
    runtime = [Detection(np.array(d.xyxy), 0.9, 0, d.name) for d in dets]
    calib = CameraCalibration(
        K=np.array([[700.0, 0, 320], [0, 700, 240], [0, 0, 1]]), D=np.zeros(5), rms=0.1, per_view_errors=np.zeros(1)
    )
    for cam in (CAMERA, calib, calib.K, (700.0, 700.0, 320.0, 240.0)):
        if isinstance(cam, tuple):
            cam = PinholeCamera(*cam)
        cmd = AvoidancePlanner(cam).step(runtime, depth)
        assert cmd.action == "slow" and cmd.distance_m == 8.0


def test_command_to_dict_is_json_ready():
    cmd = AvoidancePlanner(CAMERA).step([Det((0, 0, 10, 10), "pole")], np.full((H, W), np.nan))
    out = cmd.to_dict()
    text = json.dumps(out, allow_nan=False)
    assert json.loads(text)["distances"] == [None] and out["distance_m"] is None
    assert out["centre_region"] == list(REGION) and out["action"] == cmd.action
    assert set(out) >= {"action", "yaw_change_rad", "height_change_m", "forward_m", "distance_m", "overlap"}
    with pytest.raises(ValueError, match="action"):
        Command(action="fly")


def test_eqs_13_to_15_by_hand():
    cam = PinholeCamera(700.0, 650.0, 320.0, 240.0)
    m = manoeuvre(cam, safe_centre=(420.0, 140.0), obstacle_centre=(390.0, 300.0), range_m=5.0)
    assert m.yaw_change_rad == pytest.approx(0.1418970546041639)  # arctan(100/700), right
    assert m.off_axis_rad == pytest.approx(0.13525986383252578)  # arctan(hypot(70/700, 60/650))
    ahead = 5.0 / math.sqrt(1 + 0.1**2 + (60 / 650) ** 2)  # d·cos(Δα)
    assert m.height_change_m == pytest.approx(ahead * -100 / 650) == pytest.approx(-0.7622048635334692)
    assert m.forward_m == pytest.approx(5.004630685394629)  # d·cos(Δα)/cos(Δβ)


def test_eqs_11_12_fields_of_view():
    assert CAMERA.hfov == pytest.approx(0.8575560548920328)  # 2·arctan(320/700)
    assert CAMERA.vfov == pytest.approx(0.6605947096585073)  # 2·arctan(240/700)


def test_planner_uses_the_range_along_the_obstacle_ray():
    planner = AvoidancePlanner(CAMERA)
    # Obstacle off-centre vertically: Δα > 0, yet Δh = depth·(dy - v)/fy because d·cos(Δα) is the depth.
    dets, depth = scene(((0, 260, 640, 480), "car", 5.0))
    cmd = planner.step(dets, depth)
    assert cmd.action == "avoid"
    dy = cmd.safe_centre[1]
    assert cmd.height_change_m == pytest.approx(5.0 * (dy - 240) / 700)


def test_a_detection_far_ahead_does_not_hide_an_undetected_wall():
    """A tree crown 12 m ahead seen over a wall 2 m ahead: Algorithm 1 as written (paper mode) continues on
    the tree's distance; with the centre depth always consulted (the default) the nearer wall makes it hover."""
    dets, depth = scene(((100, 0, 540, 300), "tree", 12.0))
    depth[200:, :] = 2.0  # the wall: the lower part of the view, no detection for it
    literal = AvoidancePlanner(CAMERA, AvoidanceConfig(mode="paper")).step(dets, depth)
    assert literal.action == "continue" and literal.obstacle_index == 0
    assert literal.distances[0] == pytest.approx(12.0)
    cmd = AvoidancePlanner(CAMERA).step(dets, depth)
    assert cmd.action == "hover_rotate" and cmd.obstacle_index is None
    assert cmd.centre_depth_m == pytest.approx(2.0)
