"""The avoidance frame's speed levers change no decision: depth and detection overlapped on two threads
give the commands of the stages run one after the other, a narrower SGBM range gives the same depth
inside the planner's horizon, and grey matching keeps Table 4's ranging bar."""

from __future__ import annotations

import dataclasses
import threading

import cv2
import numpy as np
import pytest

import uadlib.avoid.pipeline as pipeline_module
from uadlib.avoid import adaptive_distances
from uadlib.avoid.pipeline import AvoidancePipeline, default_sgbm
from uadlib.avoid.record import AvoidRecorder
from uadlib.avoid.settings import SGBMSettings
from uadlib.runtime.results import Detection
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.stereo import compute_disparity, depth_from_disparity
from uadlib.worlds.obstacles import Pose, StereoRig, car, person, pole, render_stereo, tree, wall

SMALL = StereoRig().scaled(320, 240)
FULL = StereoRig()  # 640x480, f = 700 px, B = 0.12 m: the rig of Table 4's bar and of uad-avoid --sim
POSE = Pose(altitude=1.5)
# One frame per decision: open field, a pole in each band (hover, avoid, slow), an undetected wall.
SCENES = {
    "open": [],
    "pole 2 m": [pole(0.0, 2.15, radius=0.15)],
    "pole 4.5 m": [pole(0.3, 4.65, radius=0.15)],
    "pole 8 m": [pole(0.0, 8.15, radius=0.3)],
    "wall 2.5 m": [wall(0.0, 2.625, width=12.0, height=6.0)],
}


@pytest.fixture(scope="module")
def sequence():
    """A recorded sequence: the rendered pairs of SCENES and each frame's true detections."""
    frames = [render_stereo(obstacles, SMALL, POSE, seed=i) for i, obstacles in enumerate(SCENES.values())]
    dets = [[Detection(b, 0.9, i, k) for i, (b, k) in enumerate(zip(f.boxes, f.kinds)) if k != "wall"] for f in frames]
    return frames, dets


class Replay:
    """The detector stand-in: frame i's true detections on the i-th call, and which thread made the call."""

    def __init__(self, dets):
        self.dets, self.calls, self.threads = dets, 0, []

    def __call__(self, image):
        self.threads.append(threading.get_ident())
        out = self.dets[self.calls % len(self.dets)]
        self.calls += 1
        return out


def run(sequence, overlap: bool):
    frames, dets = sequence
    pipeline = AvoidancePipeline(Replay(dets), rig_calibration(SMALL), overlap=overlap)
    try:
        return [pipeline(f.left, f.right) for f in frames]
    finally:
        pipeline.close()


def test_overlapped_pipeline_decides_as_the_sequential_one(sequence):
    overlapped, sequential = run(sequence, True), run(sequence, False)
    actions = [o.command.action for o in sequential]
    assert actions == ["continue", "hover_rotate", "avoid", "slow", "hover_rotate"]  # every band is exercised
    for a, b in zip(overlapped, sequential):
        assert repr(a.command) == repr(b.command)  # repr: NaN distances compare equal
        np.testing.assert_array_equal(a.depth, b.depth)
        assert a.detections is b.detections or list(a.detections) == list(b.detections)


def test_overlap_runs_sgbm_beside_the_detector(sequence, monkeypatch):
    seen = []
    real = pipeline_module.stereo_depth

    def recording(*args):
        seen.append(threading.get_ident())
        return real(*args)

    monkeypatch.setattr(pipeline_module, "stereo_depth", recording)
    frames, dets = sequence
    for overlap in (True, False):
        seen.clear()
        detector = Replay(dets)
        pipeline = AvoidancePipeline(detector, rig_calibration(SMALL), overlap=overlap)
        out = pipeline(frames[1].left, frames[1].right)
        pipeline.close()
        assert detector.threads == [threading.get_ident()]  # the detector runs on the caller's thread
        assert (seen[0] != threading.get_ident()) == overlap
        assert set(out.timings) == set(pipeline_module.STAGES) and out.wall_ms == (out.total_ms if overlap else None)


def test_a_detector_error_surfaces_and_the_pipeline_goes_on(sequence):
    frames, dets = sequence
    calls = []

    def flaky(image):
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("detector failed")
        return dets[1]

    pipeline = AvoidancePipeline(flaky, rig_calibration(SMALL))
    with pytest.raises(RuntimeError, match="detector failed"):
        pipeline(frames[1].left, frames[1].right)
    assert pipeline(frames[1].left, frames[1].right).command.action == "hover_rotate"
    pipeline.close()


def test_the_recorder_reports_the_wall_time_of_an_overlapped_frame(sequence, tmp_path):
    out = run(sequence, True)[1]
    # Stage times that overlap: the frame took less than their sum, and its rate is the wall time's.
    stages = {"rectify": 0.0, "sgbm": 30.0, "detect": 20.0, "plan": 1.0}
    staged = dataclasses.replace(out, timings=stages, wall_ms=None)
    timed = dataclasses.replace(staged, wall_ms=31.0)
    assert staged.total_ms == 51.0 and timed.total_ms == 31.0
    recorder = AvoidRecorder(tmp_path / "run", draw=False)
    recorder.write("1", timed)
    summary = recorder.close()
    assert summary["mean_ms"]["total"] == 51.0 and summary["mean_ms"]["frame"] == 31.0
    assert summary["pipeline_fps"] == pytest.approx(1e3 / 31.0, abs=0.01)


def depth_of(frame, rig, sgbm):
    return depth_from_disparity(compute_disparity(frame.left, frame.right, sgbm), rig.focal_px, rig.baseline_m)


def test_a_range_matched_to_the_horizon_gives_the_same_depth_inside_it():
    calib = rig_calibration(FULL)
    wide = default_sgbm(calib)  # reaches 1 m: 96 disparities
    narrow = default_sgbm(calib, nearest_m=1.34)
    assert (wide.num_disparities, narrow.num_disparities) == (96, 64)
    frame = render_stereo([pole(-0.8, 2.5), tree(1.5, 7.0), car(-2.0, 11.0), pole(0.4, 5.0)], FULL, POSE, seed=5)
    a, b = depth_of(frame, FULL, wide), depth_of(frame, FULL, narrow)
    inside = np.isfinite(a) & (a > 1.4) & (a <= 10.0)
    both = inside & np.isfinite(b)
    assert both.sum() >= 0.99 * inside.sum()
    assert np.mean(np.abs(b[both] / a[both] - 1) < 0.01) > 0.99
    names = list(frame.kinds)
    np.testing.assert_allclose(
        adaptive_distances(frame.boxes, names, b), adaptive_distances(frame.boxes, names, a), rtol=0.01
    )


def grey_check(kind: str, distance: float) -> None:
    """Algorithm 2 on grey-matched SGBM depth within Table 4's bar (3 % up to 8 m, 5 % beyond)."""
    scenes = {
        "pole": ([pole(0.0, distance + 0.08, radius=0.08)], Pose(altitude=1.5)),
        "tree": ([tree(0.0, distance + 2.0, height=7.0, crown_radius=2.0)], Pose(altitude=4.6)),
        "person": ([person(0.0, distance + 0.72 * 0.22, radius=0.22)], Pose(altitude=1.2)),
        "car": ([car(0.0, distance + 2.2, length=4.4)], Pose(altitude=0.6)),
    }
    obstacles, pose = scenes[kind]
    frame = render_stereo(obstacles, FULL, pose, seed=int(distance))
    grey = default_sgbm(rig_calibration(FULL), grey=True)
    i = frame.kinds.index(kind)
    estimate = adaptive_distances(frame.boxes[i : i + 1], [kind], depth_of(frame, FULL, grey))[0]
    truth = float(frame.ranges[i])
    assert abs(estimate / truth - 1) <= (0.03 if distance <= 8 else 0.05), f"{kind} at {distance} m: {estimate:.3f}"


@pytest.mark.parametrize("kind, distance", [("car", 6.0), ("tree", 9.0)])
def test_grey_matching_keeps_table4s_bar(kind, distance):
    grey_check(kind, distance)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pole", "tree", "person", "car"])
@pytest.mark.parametrize("distance", [1.0, 2.0, 4.0, 6.0, 8.0, 10.0])
def test_grey_matching_keeps_table4s_bar_sweep(kind, distance):
    grey_check(kind, distance)


def test_grey_matching_is_uad_avoids_default_with_the_one_channel_penalties():
    calib = rig_calibration(SMALL)
    assert SGBMSettings().config(calib) == default_sgbm(calib, grey=True)
    assert (default_sgbm(calib, grey=True).p1, default_sgbm(calib, grey=True).p2) == (8, 32)
    colour = SGBMSettings(grey=False).config(calib)
    assert colour == default_sgbm(calib) and (colour.p1, colour.p2, colour.grey) == (24, 96, False)
    assert (SGBMSettings(p1=10, p2=40).config(calib).p1, SGBMSettings(p1=10, p2=40).config(calib).p2) == (10, 40)
    frame = render_stereo([pole(0.0, 3.0)], SMALL, POSE, seed=1)
    grey = SGBMSettings().config(calib)
    # Grey matching of a colour pair is matching the pair converted to grey beforehand.
    to_grey = [cv2.cvtColor(im, cv2.COLOR_BGR2GRAY) for im in (frame.left, frame.right)]
    np.testing.assert_array_equal(compute_disparity(frame.left, frame.right, grey), compute_disparity(*to_grey, grey))
