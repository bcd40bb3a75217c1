"""Depth only where the planner reads it (``AvoidancePipeline(depth="regions")``): the same commands as the
whole frame, the whole frame for the commands that read it, and Algorithm 2's ranging unchanged."""

from __future__ import annotations

import numpy as np
import pytest

import uadlib.avoid.pipeline as pipeline_module
from uadlib.avoid import AvoidanceConfig, AvoidancePlanner, adaptive_distances
from uadlib.avoid.adaptive import sample_points
from uadlib.avoid.pipeline import AvoidancePipeline, default_sgbm, region_depth, stereo_depth
from uadlib.avoid.regions import centre_region
from uadlib.avoid.settings import AvoidSettings, DetectorSettings, SGBMSettings
from uadlib.core.settings import SettingsError
from uadlib.runtime.results import Detection
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.worlds.obstacles import Pose, StereoRig, car, pole, render_stereo, tree, wall

SMALL = StereoRig().scaled(320, 240)
FULL = StereoRig()
POSE = Pose(altitude=1.5)
# continue (open, then a pole off to the side, ranged), hover, avoid, slow, an undetected wall (hover), slow again.
SCENES = [
    [],
    [pole(2.5, 6.0)],
    [pole(0.0, 2.15, radius=0.15)],
    [pole(0.3, 4.65, radius=0.15)],
    [pole(0.0, 8.15, radius=0.3)],
    [wall(0.0, 2.625, width=12.0, height=6.0)],
    [pole(0.0, 8.15, radius=0.3), tree(2.5, 9.0)],
]


@pytest.fixture(scope="module")
def sequence():
    frames = [render_stereo(obstacles, SMALL, POSE, seed=i) for i, obstacles in enumerate(SCENES)]
    dets = [[Detection(b, 0.9, i, k) for i, (b, k) in enumerate(zip(f.boxes, f.kinds)) if k != "wall"] for f in frames]
    return frames, dets


def run(sequence, depth: str, config: AvoidanceConfig | None = None):
    frames, dets = sequence
    calls = iter(dets)
    pipeline = AvoidancePipeline(lambda image: next(calls), rig_calibration(SMALL), config, depth=depth)
    return [pipeline(f.left, f.right) for f in frames]


def test_depth_in_regions_decides_as_the_whole_frame(sequence):
    regions, whole = run(sequence, "regions"), run(sequence, "full")
    actions = [o.command.action for o in whole]
    assert actions == ["continue", "continue", "hover_rotate", "avoid", "slow", "hover_rotate", "slow"]
    for a, b in zip(regions, whole):
        assert repr(a.command) == repr(b.command)  # repr: NaN distances compare equal
    assert np.isfinite(regions[1].command.distances[0])  # the pole beside the path is ranged all the same
    for i in (0, 1):  # only the regions were matched: much of the frame is left out
        assert np.isnan(regions[i].depth).mean() > np.isnan(whole[i].depth).mean() + 0.15
    # The avoid (3) and the hovers that start (2, 5) are decided again on the whole frame, and the frame
    # after the avoid (4) starts there; the frame after a hover (6) matches its regions.
    for i in range(2, 6):
        np.testing.assert_array_equal(regions[i].depth, whole[i].depth)
    assert np.isnan(regions[6].depth).mean() > np.isnan(whole[6].depth).mean() + 0.15


def _passes(monkeypatch) -> list[str]:
    passes: list[str] = []
    real_whole, real_regions = pipeline_module.stereo_depth, pipeline_module.region_depth
    monkeypatch.setattr(pipeline_module, "stereo_depth", lambda *a: passes.append("whole") or real_whole(*a))
    monkeypatch.setattr(pipeline_module, "region_depth", lambda *a: passes.append("regions") or real_regions(*a))
    return passes


def test_the_frame_after_an_avoid_starts_with_the_whole_frame(sequence, monkeypatch):
    passes = _passes(monkeypatch)
    run(sequence, "regions")
    # continue, continue, hover (regions, then whole: a hover starts), avoid (regions, then whole), slow
    # (starts whole: after the avoid), hover (regions, then whole), slow (regions)
    assert passes == ["regions"] * 3 + ["whole", "regions", "whole", "whole", "regions", "whole", "regions"]


def test_a_hover_that_goes_on_matches_only_its_regions(monkeypatch):
    # a hover starts (its turn side is read from the whole view), goes on for two frames, then ends
    scenes = [[pole(0.0, 2.15, radius=0.15)], [pole(0.1, 2.2, radius=0.15)], [pole(-0.1, 2.1, radius=0.15)], []]
    frames = [render_stereo(obstacles, SMALL, POSE, seed=i) for i, obstacles in enumerate(scenes)]
    dets = [[Detection(b, 0.9, i, k) for i, (b, k) in enumerate(zip(f.boxes, f.kinds))] for f in frames]
    whole = run((frames, dets), "full")
    assert [o.command.action for o in whole] == ["hover_rotate"] * 3 + ["continue"]
    passes = _passes(monkeypatch)
    regions = run((frames, dets), "regions")
    assert passes == ["regions", "whole", "regions", "regions", "regions"]
    for a, b in zip(regions, whole):
        assert repr(a.command) == repr(b.command)
    np.testing.assert_array_equal(regions[0].depth, whole[0].depth)  # what the simulator's free side reads


def test_the_regions_are_the_centre_and_algorithm_2s_samples(sequence):
    frames, dets = sequence
    planner = AvoidancePlanner(rig_calibration(SMALL))
    shape = frames[6].left.shape[:2]
    regions = planner.depth_regions(dets[6], shape)
    assert regions[0] == centre_region(planner.camera, shape, planner.config)
    assert len(regions) == 1 + len(dets[6])
    boxes = np.array([d.xyxy for d in dets[6]])
    points = sample_points(boxes, [d.name for d in dets[6]], shape, planner.config)
    for (x1, y1, x2, y2), inside, u, v in zip(regions[1:], points.inside, points.u, points.v):
        assert x1 <= u[inside].min() and u[inside].max() < x2
        assert y1 <= v[inside].min() and v[inside].max() < y2
    assert planner.depth_regions([], shape) == regions[:1]


@pytest.mark.parametrize("kind, distance", [("pole", 4.0), ("car", 6.0), ("tree", 9.0)])
def test_algorithm_2_ranges_as_on_the_whole_frame(kind, distance):
    scenes = {
        "pole": ([pole(1.2, distance + 0.08, radius=0.08)], Pose(altitude=1.5)),
        "tree": ([tree(-1.5, distance + 2.0, height=7.0, crown_radius=2.0)], Pose(altitude=4.6)),
        "car": ([car(2.0, distance + 2.2, length=4.4)], Pose(altitude=0.6)),
    }
    obstacles, pose = scenes[kind]
    frame = render_stereo(obstacles, FULL, pose, seed=int(distance))
    calib = rig_calibration(FULL)
    sgbm = default_sgbm(calib)
    i = frame.kinds.index(kind)
    dets = [Detection(frame.boxes[i], 0.9, 0, kind)]
    regions = AvoidancePlanner(calib).depth_regions(dets, frame.left.shape[:2])
    part = region_depth(frame.left, frame.right, calib, sgbm, regions)
    whole = stereo_depth(frame.left, frame.right, calib, sgbm)
    a = adaptive_distances(frame.boxes[i : i + 1], [kind], part)[0]
    b = adaptive_distances(frame.boxes[i : i + 1], [kind], whole)[0]
    assert a == pytest.approx(b, rel=1e-3)
    truth = float(frame.ranges[i])
    assert abs(a / truth - 1) <= (0.03 if distance <= 8 else 0.05)  # Table 4's bar


def test_a_bad_depth_mode_and_regions_with_overlap_are_refused():
    calib = rig_calibration(SMALL)
    with pytest.raises(ValueError, match="depth must be one of full, regions"):
        AvoidancePipeline(lambda image: [], calib, depth="centre")
    with pytest.raises(ValueError, match="needs the detections first"):
        AvoidancePipeline(lambda image: [], calib, depth="regions", overlap=True)


def test_regions_is_an_sgbm_setting(tmp_path):
    assert SGBMSettings().depth == "regions"  # uad-avoid's default
    assert SGBMSettings(regions=False).depth == "full"
    assert AvoidSettings().sgbm.regions is True
    from uadlib.avoid.settings import load_avoid_settings

    path = tmp_path / "avoid.yaml"
    path.write_text("sgbm:\n  regions: false\n")
    assert load_avoid_settings(path).sgbm.depth == "full"
    path.write_text("sgbm:\n  regions: sometimes\n")
    with pytest.raises(SettingsError):
        load_avoid_settings(path)


def test_uad_avoids_detector_does_not_spin(monkeypatch):
    """The avoidance frame runs SGBM on the cores right after detection: its detector's workers sleep."""
    import uadlib.runtime as runtime
    from uadlib.avoid.run import make_detector

    seen = {}
    monkeypatch.setattr(runtime, "Detector", lambda model, **kw: seen.update(kw, model=model))
    make_detector(AvoidSettings(detector=DetectorSettings(model="m.onnx")))
    assert seen["model"] == "m.onnx" and seen["spinning"] is False
    make_detector(AvoidSettings(detector=DetectorSettings(model="m.onnx", spinning=True)))
    assert seen["spinning"] is True


def test_the_planner_config_reaches_the_regions():
    """A bigger drone grows the centre region: the first region follows the planner's config."""
    calib = rig_calibration(SMALL)
    small = AvoidancePlanner(calib).depth_regions([], (240, 320))[0]
    big = AvoidancePlanner(calib, AvoidanceConfig(drone_width_m=1.5)).depth_regions([], (240, 320))[0]
    assert big[2] - big[0] > small[2] - small[0]


def test_paper_modes_avoid_reads_only_the_regions(sequence, monkeypatch):
    paper = AvoidanceConfig(mode="paper")
    frames, dets = sequence
    whole = run((frames[3:5], dets[3:5]), "full", paper)
    assert [o.command.action for o in whole] == ["avoid", "slow"]
    passes = _passes(monkeypatch)
    regions = run((frames[3:5], dets[3:5]), "regions", paper)
    assert passes == ["regions", "regions"]  # its free area is the area free of detections
    for a, b in zip(regions, whole):
        assert repr(a.command) == repr(b.command)
