"""Algorithm 1 exactly as written (``AvoidanceConfig(mode="paper")``): one test per branch of the
pseudo-code, the readings taken where it is ambiguous, and where the default "robust" mode differs.

The pseudo-code (paper 000, Algorithm 1):

    If O_i then
        If S > 10 % then
            If d <= 10 m then
                6 m < d <= 10 m: slow flight; 3 m < d <= 6 m: safe zone selection; else hover and rotate
            Else continue flight
        Else continue flight
    Else
        If D <= 10 m then
            3 m < D <= 10 m: slow flight; 0 m < D <= 3 m: hover and rotate
        Else continue flight
"""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from uadlib.avoid import AvoidanceConfig, AvoidancePlanner, PinholeCamera

CAMERA = PinholeCamera(700.0, 700.0, 320.0, 240.0)
H, W = 480, 640
FAR = 50.0
PAPER = AvoidanceConfig(mode="paper")
# A pole right of the image centre: S = 65·280 / 98000 (the centre region is (145, 100)-(495, 380)).
POLE = (430, 0, 500, 480)
POLE_S = 65 * 280 / 98000


@dataclass
class Det:
    xyxy: tuple
    name: str


def scene(*obstacles, background=FAR):
    """Depth map with each obstacle's box filled with its depth; detections for them."""
    depth = np.full((H, W), background, np.float64)
    dets = []
    for box, name, d in obstacles:
        x1, y1, x2, y2 = box
        depth[int(y1) : int(math.ceil(y2)), int(x1) : int(math.ceil(x2))] = d
        dets.append(Det(box, name))
    return dets, depth


def paper(dets, depth):
    return AvoidancePlanner(CAMERA, PAPER).step(dets, depth)


def robust(dets, depth):
    return AvoidancePlanner(CAMERA).step(dets, depth)


def test_modes_and_the_papers_thresholds():
    cfg = AvoidanceConfig()
    assert cfg.mode == "robust" and PAPER.mode == "paper"
    assert (PAPER.overlap_threshold, PAPER.slow_distance_m, PAPER.avoid_distance_m, PAPER.hover_distance_m) == (
        0.1,
        10.0,
        6.0,
        3.0,
    )
    with pytest.raises(ValueError, match="AvoidanceConfig.mode"):
        AvoidanceConfig(mode="literal")


# --- If O_i, If S > 10 %, If d <= 10 m --------------------------------------------------------------


@pytest.mark.parametrize("d", [6.01, 8.0, 10.0])
def test_branch_obstacle_S_over_10_d_6_to_10_slow_flight(d):
    cmd = paper(*scene((POLE, "pole", d)))
    assert cmd.action == "slow", cmd.reason
    assert cmd.obstacle_index == 0 and cmd.distance_m == pytest.approx(d) and cmd.overlap == pytest.approx(POLE_S)
    assert cmd.safe_area is None and cmd.yaw_change_rad == cmd.height_change_m == cmd.forward_m == 0.0


@pytest.mark.parametrize("d", [3.01, 4.5, 6.0])
def test_branch_obstacle_S_over_10_d_3_to_6_safe_zone_selection(d):
    cmd = paper(*scene((POLE, "pole", d)))
    assert cmd.action == "avoid", cmd.reason
    assert cmd.obstacle_index == 0 and cmd.distance_m == pytest.approx(d)
    # The box touches the 16 px cell columns 26-31 (416-512 px): the larger free area is the left one.
    assert cmd.safe_area == (0.0, 0.0, 416.0, 480.0) and cmd.safe_centre == (208.0, 240.0)
    assert cmd.yaw_change_rad == pytest.approx(math.atan((208 - 320) / 700))  # Eq. 13: turn left
    assert cmd.height_change_m == pytest.approx(0.0)  # Eq. 14 with dy = v
    assert cmd.forward_m == pytest.approx(d * math.hypot(1.0, 112 / 700))  # Eq. 15: depth / cos(Δβ)


@pytest.mark.parametrize("d", [0.5, 2.0, 3.0])
def test_branch_obstacle_S_over_10_d_at_most_3_hover_and_rotate(d):
    cmd = paper(*scene((POLE, "pole", d)))
    assert cmd.action == "hover_rotate", cmd.reason
    assert cmd.obstacle_index == 0 and cmd.distance_m == pytest.approx(d) and cmd.safe_area is None


@pytest.mark.parametrize("d", [10.01, 30.0])
def test_branch_obstacle_S_over_10_d_over_10_continue_flight(d):
    cmd = paper(*scene((POLE, "pole", d)))
    assert cmd.action == "continue", cmd.reason
    assert cmd.obstacle_index == 0 and cmd.distance_m == pytest.approx(d) and cmd.overlap == pytest.approx(POLE_S)


# --- If O_i, S <= 10 % -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "box, s",
    [
        ((0, 0, 60, 60), 0.0),  # in the top-left corner, off the centre region
        ((145, 100, 180, 380), 0.1),  # 35·280 / 98000: exactly 10 %, not over it
    ],
)
def test_branch_obstacle_S_at_most_10_continue_flight(box, s):
    # The detection is 1 m away and a wall fills the rest of the view 2 m ahead: the pseudo-code still
    # says continue, as a detection was made and none covers over 10 % of the centre region.
    dets, depth = scene((box, "pole", 1.0), background=2.0)
    cmd = paper(dets, depth)
    assert cmd.action == "continue", cmd.reason
    assert cmd.overlap == pytest.approx(s) and cmd.obstacle_index is None
    assert cmd.distances[0] == pytest.approx(1.0)
    assert math.isnan(cmd.centre_depth_m)  # D is not consulted when an obstacle is detected


# --- Else (no obstacle detected): the centre depth D --------------------------------------------------


@pytest.mark.parametrize("d", [3.01, 6.0, 10.0])
def test_branch_no_obstacle_D_3_to_10_slow_flight(d):
    cmd = paper([], np.full((H, W), d))
    assert cmd.action == "slow", cmd.reason
    assert cmd.distance_m == pytest.approx(d) == cmd.centre_depth_m and cmd.obstacle_index is None


@pytest.mark.parametrize("d", [0.5, 2.0, 3.0])
def test_branch_no_obstacle_D_0_to_3_hover_and_rotate(d):
    cmd = paper([], np.full((H, W), d))
    assert cmd.action == "hover_rotate", cmd.reason
    assert cmd.distance_m == pytest.approx(d) == cmd.centre_depth_m and cmd.obstacle_index is None


@pytest.mark.parametrize("d", [10.01, 50.0])
def test_branch_no_obstacle_D_over_10_continue_flight(d):
    cmd = paper([], np.full((H, W), d))
    assert cmd.action == "continue", cmd.reason
    assert cmd.distance_m == pytest.approx(d) == cmd.centre_depth_m


def test_branch_no_obstacle_corridor_clear_continue_flight():
    # 50 m everywhere but no valid depth where the corridor reaches at 50 m (±10.5 x ±8.4 px around the
    # principal point): D = +inf, the corridor is clear as far as the depth reaches.
    depth = np.full((H, W), FAR)
    depth[230:251, 308:333] = np.nan
    cmd = paper([], depth)
    assert cmd.action == "continue" and cmd.centre_depth_m == math.inf


# --- Readings taken where the pseudo-code is ambiguous ------------------------------------------------


def test_reading_no_valid_D_is_not_D_within_10_m_continue_flight():
    nan = np.full((H, W), np.nan)
    cmd = paper([], nan)
    assert cmd.action == "continue" and math.isnan(cmd.centre_depth_m) and "no valid depth" in cmd.reason
    assert robust([], nan).action == "hover_rotate"  # the default's blind_action


def test_reading_obstacle_without_valid_d_continue_flight():
    dets, depth = scene(((250, 150, 390, 330), "person", np.nan), background=2.0)
    cmd = paper(dets, depth)
    assert cmd.action == "continue" and cmd.obstacle_index == 0 and math.isnan(cmd.distance_m)
    # The default: at least slow for an unknown distance, and the 2 m centre depth makes it hover.
    assert robust(dets, depth).action == "hover_rotate"
    dets, depth = scene(((250, 150, 390, 330), "person", np.nan))
    assert robust(dets, depth).action == "slow"


@pytest.mark.parametrize("near, action", [(12.0, "slow"), (5.0, "avoid"), (2.5, "hover_rotate")])
def test_reading_several_detections_the_most_urgent_decides(near, action):
    dets, depth = scene(
        ((150, 100, 250, 380), "tree", 9.0),  # S > 10 %: slow
        ((300, 150, 420, 330), "car", near),  # S > 10 %
        ((470, 350, 520, 400), "person", 1.5),  # nearest, but S < 10 %: continue
    )
    cmd = paper(dets, depth)
    assert cmd.action == action, cmd.reason
    assert cmd.obstacle_index == (0 if near > 10 else 1)
    assert cmd.distance_m == pytest.approx(9.0 if near > 10 else near)


def test_reading_safe_zone_is_the_largest_area_free_of_detections():
    # A car filling the lower view 4 m ahead: 192 px are free above it, the drone needs 700·1.2/4 = 210.
    dets, depth = scene(((0, 200, 640, 480), "car", 4.0))
    cmd = paper(dets, depth)
    assert cmd.action == "avoid" and cmd.safe_area == (0.0, 0.0, 640.0, 192.0)
    assert cmd.height_change_m == pytest.approx(4.0 * (96 - 240) / 700)  # Eq. 14: rise
    assert robust(dets, depth).action == "hover_rotate"  # the default wants room for the drone
    # An undetected wall 4 m away on the left does not occupy the paper's safe area.
    dets, depth = scene((POLE, "pole", 4.5))
    depth[:, :416] = 4.0
    cmd = paper(dets, depth)
    assert cmd.action == "avoid" and cmd.safe_area == (0.0, 0.0, 416.0, 480.0)
    # The default sees the wall: only the 128 px band right of the pole is free, too narrow at 4 m.
    assert robust(dets, depth).action == "hover_rotate"


def test_reading_safe_zone_with_no_area_free_of_detections_hover_and_rotate():
    cmd = paper(*scene(((0, 0, 640, 480), "car", 5.0)))
    assert cmd.action == "hover_rotate" and cmd.safe_area is None and "no area free" in cmd.reason


# --- Where the default ("robust") mode deliberately differs ------------------------------------------


def test_default_differs_a_detection_with_S_0_and_a_wall_2_m_ahead():
    """A detection off the centre region (S = 0) and an undetected wall 2 m ahead: the paper continues
    (an obstacle was detected, so D is not looked at); the default consults D and hovers."""
    dets, depth = scene(((0, 0, 60, 60), "pole", 20.0), background=2.0)
    assert paper(dets, depth).action == "continue"
    cmd = robust(dets, depth)
    assert cmd.action == "hover_rotate" and cmd.centre_depth_m == pytest.approx(2.0)


def test_default_differs_a_far_detection_over_a_near_wall():
    """A tree crown 12 m ahead over a wall 2 m ahead: the paper continues on d; the default hovers on D."""
    dets, depth = scene(((100, 0, 540, 300), "tree", 12.0))
    depth[200:, :] = 2.0
    lit = paper(dets, depth)
    assert lit.action == "continue" and lit.obstacle_index == 0 and lit.distance_m == pytest.approx(12.0)
    cmd = robust(dets, depth)
    assert cmd.action == "hover_rotate" and cmd.obstacle_index is None


def test_default_agrees_where_the_paper_is_unambiguous():
    for d in (2.0, 4.5, 8.0, 20.0):
        dets, depth = scene((POLE, "pole", d))
        assert robust(dets, depth).action == paper(dets, depth).action
        assert robust([], np.full((H, W), d)).action == paper([], np.full((H, W), d)).action
