"""Algorithm 1 on rendered stereo frames with SGBM depth: the situations of paper 000's Fig. 12."""

import math

import numpy as np
import pytest

from uadlib.avoid import AvoidancePlanner
from uadlib.stereo import SGBMConfig, compute_disparity, depth_from_disparity
from uadlib.worlds.obstacles import Pose, StereoRig, pole, render_stereo, wall

RIG = StereoRig(width=640, height=480, focal_px=700.0, baseline_m=0.12)
SGBM = SGBMConfig(num_disparities=96, block_size=5, p1=24, p2=96)
POSE = Pose(altitude=1.5)


def plan(obstacles, detect=True):
    frame = render_stereo(obstacles, RIG, POSE, seed=3)
    depth = depth_from_disparity(compute_disparity(frame.left, frame.right, SGBM), RIG.focal_px, RIG.baseline_m)
    boxes = frame.boxes if detect else np.zeros((0, 4))
    names = list(frame.kinds) if detect else []
    return AvoidancePlanner(RIG).plan(boxes, names, depth), frame


def test_open_field_continues():
    cmd, _ = plan([])
    assert cmd.action == "continue", cmd.reason


def test_pole_ahead_hovers_when_near():
    cmd, _ = plan([pole(0.0, 2.15, radius=0.15)])
    assert cmd.action == "hover_rotate" and cmd.obstacle_index == 0, cmd.reason
    assert cmd.distance_m == pytest.approx(2.0, rel=0.03)


def test_thin_pole_under_the_overlap_threshold_is_caught_by_the_centre_depth():
    # 0.3 m at 8 m is 26 px: S = 26·280 / 98000 = 7 % < 10 %, so Algorithm 1 takes the no-obstacle branch;
    # the pole stands in the corridor ahead, so D finds it and the drone slows down all the same.
    cmd, _ = plan([pole(0.0, 8.15, radius=0.15)])
    assert cmd.overlaps[0] < 0.1 and cmd.obstacle_index is None
    assert cmd.action == "slow" and cmd.distance_m == pytest.approx(8.0, rel=0.03)


def test_pole_in_the_avoid_band_steers_to_the_larger_free_side():
    cmd, frame = plan([pole(0.3, 4.65, radius=0.15)])  # nearest surface 4.5 m ahead, a little to the right
    assert cmd.action == "avoid", cmd.reason
    x1, y1, x2, y2 = cmd.safe_area
    bx1, _, bx2, _ = frame.boxes[0]
    assert x2 <= bx1 or x1 >= bx2  # the safe area leaves the pole out
    assert cmd.yaw_change_rad < 0 and cmd.safe_centre[0] < RIG.cx  # more room on the left: turn left
    # Eq. 13 on the chosen centre, Eq. 15 for the forward distance.
    assert cmd.yaw_change_rad == pytest.approx(math.atan((cmd.safe_centre[0] - RIG.cx) / RIG.fx))
    assert cmd.forward_m == pytest.approx(cmd.distance_m / math.cos(cmd.yaw_change_rad))


@pytest.mark.parametrize("distance, action", [(2.5, "hover_rotate"), (8.0, "slow")])
def test_undetected_wall_is_judged_by_the_centre_depth(distance, action):
    # Fig. 12d: a wall the detector does not name; the centre region's depth D decides.
    cmd, _ = plan([wall(0.0, distance + 0.125, width=12.0, height=6.0)], detect=False)
    assert cmd.action == action, cmd.reason
    assert cmd.obstacle_index is None and cmd.distance_m == pytest.approx(distance, rel=0.03)
