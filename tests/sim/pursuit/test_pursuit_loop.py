"""The closed pursuit loop: the servo keeps a moving target centred (and hovering does not), the
measures by hand, and the ground-truth stand-in detector's region and resolution rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uadlib.sim.pursuit.loop import PursuitRun, TruthBoxDetector, central_third, iou_xyxy, simulate_pursuit
from uadlib.track import FullFrameTracker, SearchAreaTracker, ServoConfig

W, H, F = 320, 240, 230.0


class PinholeWorld:
    """A tiny stand-in of the pursuit world: a 0.5 m target on a smooth 3-D path, a follower flown by
    (vx right, vy down, vz forward, yaw_rate) commands, a pinhole camera; x right, y down, z forward."""

    def __init__(self, fps: float = 30.0):
        self.t, self.dt = 0.0, 1 / fps
        self.position, self.yaw = np.zeros(3), 0.0

    def target(self) -> np.ndarray:
        t = self.t
        return np.array([3.0 * math.sin(0.9 * t), 0.8 * math.sin(1.3 * t), 6.0 + 2.0 * math.sin(0.5 * t)])

    def _camera(self) -> np.ndarray:
        rel = self.target() - self.position
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([c * rel[0] - s * rel[2], rel[1], s * rel[0] + c * rel[2]])

    def target_box(self):
        x, y, z = self._camera()
        if z < 0.3:
            return None
        u, v, half = F * x / z + W / 2, F * y / z + H / 2, F * 0.25 / z
        if not (0 <= u < W and 0 <= v < H):
            return None
        return np.array([u - half, v - half * 0.6, u + half, v + half * 0.6])

    def target_distance(self) -> float:
        return float(np.linalg.norm(self.target() - self.position))

    def render(self) -> np.ndarray:
        return np.zeros((H, W, 3), np.uint8)

    def step(self, command) -> None:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        right, forward = np.array([c, 0, -s]), np.array([s, 0, c])
        self.position = self.position + self.dt * (command.vx * right + command.vz * forward)
        self.position[1] += self.dt * command.vy
        self.yaw += self.dt * command.yaw_rate
        self.t += self.dt


def test_the_servo_keeps_the_target_in_the_central_third():
    world = PinholeWorld()
    tracker = SearchAreaTracker(TruthBoxDetector(world, jitter=0.03, recall=0.9, seed=1))
    run = simulate_pursuit(world, tracker, ServoConfig(), n_frames=240, render=False)
    assert run.frames == 240 and run.losses == 0
    assert run.centred_while_locked >= 0.9 and run.locked.mean() > 0.95
    assert run.mean_iou > 0.7
    assert {"right", "left"} & {a for name in run.actions for a in name.split("+")}
    summary = run.summary()
    assert summary["losses_of_lock"] == 0 and summary["frames"] == 240


def test_hovering_loses_the_target_from_the_centre():
    """The same world with every command inside the dead-band: the loop's success above is the servo's."""
    world = PinholeWorld()
    still = ServoConfig(deadband_u=10, deadband_v=10, deadband_s=10)
    run = simulate_pursuit(world, FullFrameTracker(TruthBoxDetector(world)), still, n_frames=240, render=False)
    assert set(run.actions) == {"hover"}
    assert run.centred.mean() < 0.5


def test_a_reference_distance_scales_the_first_box():
    # the target starts 6 m away: the reference at 12 m is half its size (back away), at 3 m twice (close in)
    for distance, action in ((12.0, "backward"), (3.0, "forward")):
        world = PinholeWorld()
        run = simulate_pursuit(world, FullFrameTracker(TruthBoxDetector(world, jitter=0)), None, 1, False, distance)
        assert action in run.actions[0]
    with pytest.raises(ValueError, match="reference_distance"):
        simulate_pursuit(PinholeWorld(), FullFrameTracker(TruthBoxDetector(world)), None, 1, False, 0.0)


def test_measures_by_hand():
    truth = np.array([[140, 100, 180, 140], [0, 0, 20, 20], [150, 110, 170, 130], [150, 110, 170, 130]], float)
    boxes = np.array([[140, 100, 180, 140], [np.nan] * 4, [150, 110, 170, 120], [0, 0, 5, 5]], float)
    run = PursuitRun((W, H), truth, boxes, np.array([False, True, False, False]), np.ones(4), ["hover"] * 4,
                     np.zeros((4, 4)))  # fmt: skip
    np.testing.assert_allclose(run.ious, [1.0, 0.0, 0.5, 0.0])
    assert run.locked.tolist() == [True, False, True, False]  # the last box does not touch the target
    assert run.centred.tolist() == [True, False, True, True]
    assert run.centred_while_locked == 1.0 and run.losses == 2
    assert run.mean_iou == pytest.approx(1.5 / 4)


def test_central_third_and_iou_helpers():
    boxes = np.array([[90, 70, 110, 90], [106, 80, 108, 82], [0, 0, 10, 10], [np.nan] * 4])
    assert central_third(boxes, (W, H)).tolist() == [False, True, False, False]  # centre x 100 < 320 / 3
    np.testing.assert_allclose(iou_xyxy(boxes[:1], np.array([[100, 70, 120, 90]])), [1 / 3])


def test_truth_stand_in_searches_its_region_at_the_region_scale():
    class Fixed:
        def target_box(self):
            return np.array([100.0, 100.0, 104.0, 104.0])  # a 4-pixel target

    det = TruthBoxDetector(Fixed(), recall=1.0, jitter=0.0, min_input_px=8, input_size=320)
    assert det(np.zeros((H, W, 3), np.uint8)) == []  # 4 px at gain 1: too small on the whole frame
    found = det.detect_region(None, (80, 80, 160, 160))  # an 80-px region scaled by 4: 16 px
    np.testing.assert_allclose(found[0].xyxy, [100, 100, 104, 104])
    assert det.detect_region(None, (0, 0, 60, 60)) == []  # the centre is outside the region
    with pytest.raises(ValueError, match="recall"):
        TruthBoxDetector(Fixed(), recall=2)


def test_the_pursuit_world_runs_in_the_loop():
    pytest.importorskip("uadlib.worlds.pursuit.world")
    from uadlib.worlds.pursuit.world import PursuitWorld

    world = PursuitWorld(0, image_size=(160, 120))
    run = simulate_pursuit(world, SearchAreaTracker(TruthBoxDetector(world)), ServoConfig(), 8, render=False)
    assert run.frames == 8 and np.isfinite(run.distances).all()
    assert run.locked[0]
