"""The per-frame pipeline of uad-avoid (rectify, SGBM, detect, plan), its overlay and its recorder."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from uadlib.avoid import AvoidancePlanner, Command
from uadlib.avoid.overlay import command_text, draw_decision
from uadlib.avoid.pipeline import STAGES, AvoidancePipeline, default_sgbm
from uadlib.avoid.record import AvoidRecorder
from uadlib.runtime.results import Detection
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.worlds.obstacles import Pose, StereoRig, pole, render_stereo, tree

RIG = StereoRig().scaled(320, 240)


@pytest.fixture(scope="module")
def frame():
    return render_stereo([pole(0.0, 4.0, radius=0.15), tree(-2.5, 9.0)], RIG, Pose(), seed=3)


def _truth(frame):
    dets = [Detection(b, 0.9, i, k) for i, (b, k) in enumerate(zip(frame.boxes, frame.kinds))]
    return lambda image: dets


def test_the_sgbm_range_reaches_the_nearest_distance():
    cfg = default_sgbm(rig_calibration(RIG), nearest_m=1.0)
    assert cfg.num_disparities % 16 == 0
    assert cfg.num_disparities - 1 >= RIG.focal_px * RIG.baseline_m / 1.0


def test_the_pipeline_decides_on_its_own_depth_and_detections(frame):
    pipeline = AvoidancePipeline(_truth(frame), rig_calibration(RIG))
    out = pipeline(frame.left, frame.right)
    assert set(out.timings) == set(STAGES) and all(v >= 0 for v in out.timings.values())
    assert out.depth.shape == frame.depth.shape and out.left.shape == frame.left.shape
    again = AvoidancePlanner(rig_calibration(RIG)).step(out.detections, out.depth)
    assert again == out.command
    # the pole 4 m ahead fills the centre region: the stereo range of it is close to the truth
    i = list(frame.kinds).index("pole")
    assert out.command.distances[i] == pytest.approx(frame.ranges[i], rel=0.05)


def test_an_image_of_another_size_is_a_clear_error(frame):
    pipeline = AvoidancePipeline(_truth(frame), rig_calibration(RIG))
    with pytest.raises(ValueError, match="calibration is for 320x240"):
        pipeline(frame.left[:, :300], frame.right[:, :300])


def test_a_rotated_rig_is_rectified_before_matching(frame):
    calib = rig_calibration(RIG)
    angle = np.deg2rad(1.0)
    R1 = np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]])
    rotated = dataclasses.replace(calib, R1=R1)
    assert AvoidancePipeline(_truth(frame), calib)._maps is None
    pipeline = AvoidancePipeline(_truth(frame), rotated)
    assert pipeline._maps is not None
    out = pipeline(frame.left, frame.right)
    assert not np.array_equal(out.left, frame.left)  # the left image was remapped


def test_overlay_and_recorder_write_what_was_decided(frame, tmp_path):
    pipeline = AvoidancePipeline(_truth(frame), rig_calibration(RIG))
    out = pipeline(frame.left, frame.right)
    drawn = draw_decision(out.left, out.detections, out.command)
    assert drawn.shape == out.left.shape and not np.array_equal(drawn, out.left)
    recorder = AvoidRecorder(tmp_path / "run")
    record = recorder.write("000001", out)
    recorder.write("000002", out)
    recorder.skip("000003", "cannot be read")
    summary = recorder.close(model="fake")
    lines = (tmp_path / "run" / "commands.jsonl").read_text().splitlines()
    assert len(lines) == 2 and json.loads(lines[0]) == json.loads(json.dumps(record))
    assert json.loads(lines[0])["command"]["action"] == out.command.action
    assert len(json.loads(lines[0])["detections"]) == len(frame.boxes)
    assert (tmp_path / "run" / "overlays" / "000001.jpg").is_file()
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved == summary and saved["frames"] == 2 and saved["actions"] == {out.command.action: 2}
    assert saved["skipped"] == ["000003: cannot be read"] and saved["model"] == "fake"
    assert saved["mean_ms"]["total"] == pytest.approx(sum(out.timings.values()), abs=0.05)


def test_command_text_names_the_manoeuvre():
    cmd = Command("avoid", yaw_change_rad=np.deg2rad(10.0), height_change_m=-0.5, forward_m=4.0, distance_m=5.0)
    assert command_text(cmd) == "avoid  yaw +10.0 deg  dh -0.50 m  e 4.00 m  d 5.00 m"
    assert command_text(Command("continue")) == "continue"
