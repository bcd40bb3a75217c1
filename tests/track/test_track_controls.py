"""The follower's controls from the action tracker's moves (paper 001, Sec. 2.3), hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from uadlib.track.actions import ACTIONS
from uadlib.track.controls import (
    ActionControl,
    action_command,
    action_steps,
    controls_from_actions,
    make_controller,
)
from uadlib.track.servo import ServoConfig, VisualServo

FREE = ServoConfig(max_accel=None, max_yaw_accel=None)  # no rate limits: the requests come through as asked


def test_each_translation_maps_to_its_direction_and_double_steps_count_twice():
    assert tuple(action_steps(["left"])) == (-1, 0, 0)
    assert tuple(action_steps(["right2"])) == (2, 0, 0)
    assert tuple(action_steps(["up2"])) == (0, -2, 0)
    assert tuple(action_steps(["down"])) == (0, 1, 0)
    assert tuple(action_steps(["left", "left2", "right"])) == (-2, 0, 0)


def test_scalings_are_forward_and_backward_and_aspect_changes_are_nothing():
    assert controls_from_actions(["scale_down"]) == ("forward",)  # the target shrank: it is farther
    assert controls_from_actions(["scale_up"]) == ("backward",)
    assert controls_from_actions(["wider", "taller", "wider"]) == ()
    assert controls_from_actions(["stop"]) == ()


def test_the_fig9_sequence_gives_left_down_forward():
    # Fig. 9: left, down, left, two downscales ("two moves forward"), stop
    moves = ["left", "down", "left", "scale_down", "scale_down", "stop"]
    assert tuple(action_steps(moves)) == (-2, 1, 2)
    assert controls_from_actions(moves) == ("left", "down", "forward")


def test_moves_that_cancel_give_hover_and_ids_equal_names():
    assert controls_from_actions(["left", "right", "up", "down2", "up"]) == ()  # -1 + 2 - 1 on v
    ids = [ACTIONS.index(a) for a in ("right", "up", "scale_up")]
    expected = ("right", "up", "backward")
    assert controls_from_actions(ids) == controls_from_actions(["right", "up", "scale_up"]) == expected


def test_unknown_actions_are_refused():
    with pytest.raises(ValueError, match="unknown box action"):
        action_steps(["jump"])
    with pytest.raises(ValueError, match="out of range"):
        action_steps([len(ACTIONS)])


def test_command_velocities_are_the_servo_full_speeds():
    c = action_command(["right"], FREE)
    assert c.action == "right" and c.yaw_rate == pytest.approx(2.0) and c.vx == 0.0  # lateral="yaw" turns
    c = action_command(["left2"], ServoConfig(lateral="strafe", max_accel=None))
    assert c.vx == pytest.approx(-4.0) and c.yaw_rate == 0.0
    c = action_command(["up", "scale_down"], FREE)
    assert c.action == "up+forward" and c.vy == pytest.approx(-4.0) and c.vz == pytest.approx(3.0)
    c = action_command(["scale_up"], FREE)
    assert c.action == "backward" and c.vz == pytest.approx(-3.0)
    c = action_command([], FREE)
    assert c.action == "hover" and np.all(c.velocity() == 0)


def test_rate_limits_apply_as_for_the_servo():
    config = ServoConfig()  # 15 rad/s^2 over 1/30 s: the yaw rate changes by at most 0.5 rad/s per command
    first = action_command(["right"], config)
    assert first.yaw_rate == pytest.approx(0.5)
    second = action_command(["right"], config, previous=first)
    assert second.yaw_rate == pytest.approx(1.0)


def test_errors_are_recorded_but_do_not_choose_the_controls():
    box = [400.0, 220.0, 440.0, 260.0]  # centre (420, 240) in 640x480: eu = 100 / 320; size 40
    c = action_command([], FREE, box_xyxy=box, image_size=(640, 480), reference_size=40.0)
    assert c.action == "hover"  # off-centre but still: the actions path asks for nothing
    assert c.errors == pytest.approx((0.3125, 0.0, 0.0))


class _FakeActionTracker:
    def __init__(self, actions):
        self.last_actions = tuple(ACTIONS.index(a) for a in actions)


def test_action_control_reads_the_tracker_and_hovers_when_the_target_is_lost():
    control = ActionControl(_FakeActionTracker(["left", "scale_down"]), FREE)
    box = (300.0, 220.0, 340.0, 260.0)
    assert control(box, (640, 480)).action == "left+forward"
    assert control.reference_size == pytest.approx(40.0)  # the first box, as the servo takes it
    assert control(None, (640, 480)).action == "hover"
    control.reset(box, reference_size=20.0)
    assert control.previous is None and control.reference_size == 20.0


def test_make_controller_follows_the_servo_settings_and_refuses_what_cannot_work():
    assert isinstance(make_controller(object()), VisualServo)
    assert isinstance(make_controller(object(), ServoConfig(control="servo")), VisualServo)
    control = make_controller(_FakeActionTracker(["up"]), ServoConfig(control="actions", max_accel=None), 30.0)
    assert isinstance(control, ActionControl) and control.reference_size == 30.0
    assert control((0.0, 0.0, 30.0, 30.0), (640, 480)).vy == pytest.approx(-4.0)
    with pytest.raises(ValueError, match="action-decision tracker"):
        make_controller(object(), ServoConfig(control="actions"))
    with pytest.raises(ValueError, match="ServoConfig.control must be"):
        ServoConfig(control="joystick")
    with pytest.raises(ValueError, match="make_controller"):
        VisualServo(ServoConfig(control="actions"))  # the servo cannot serve the actions path silently


def test_the_action_tracker_reports_the_moves_of_each_frame(tmp_path):
    torch = pytest.importorskip("torch")
    from uadlib.export.action import export_action_net
    from uadlib.models.action_net import ActionNet, ActionNetConfig
    from uadlib.track.adnet import ActionTracker, ActionTrackerConfig

    torch.manual_seed(0)
    net = ActionNet(ActionNetConfig(patch_size=64, channels=(8, 8, 8), fc=16, history=3)).eval()
    path, _ = export_action_net(net, tmp_path / "tiny.onnx", alpha=0.03, context=1.5)
    tracker = ActionTracker(path, ActionTrackerConfig(max_actions=5))
    frame = np.random.default_rng(0).integers(0, 255, (72, 96, 3)).astype(np.uint8)
    tracker.reset((30, 20, 54, 38))
    for _ in range(3):
        tracker.update(frame)
        assert len(tracker.last_actions) == tracker.actions_per_frame[-1] <= 5
        assert ACTIONS.index("stop") not in tracker.last_actions
    tracker.reset()
    assert tracker.last_actions == ()
