"""Perception stand-ins of the avoidance flight: the noisy ground-truth detector and the depth sources."""

import numpy as np
import pytest

from uadlib.avoid.pipeline import default_sgbm
from uadlib.runtime.results import Detection
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.sim.flight.perception import (
    DETECTOR_CLASSES,
    FlightPerception,
    ImageDetector,
    SGBMDepth,
    TruthDepth,
    TruthDetector,
    image_perception,
    noisy_depth,
)
from uadlib.worlds.obstacles import Pose, StereoFrame, StereoRig, person, pole, render_stereo, tree, wall

RIG = StereoRig().scaled(160, 120)


def _frame(boxes, kinds, shape=(120, 160)):
    depth = np.full(shape, 10.0)
    boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
    return StereoFrame(
        np.zeros((0, 0, 3), np.uint8),
        np.zeros((0, 0, 3), np.uint8),
        depth,
        np.zeros(shape, np.int32),
        boxes,
        tuple(kinds),
        np.arange(len(kinds)),
        np.full(len(kinds), 10.0),
    )


BOXES = [[10, 20, 30, 80], [50, 10, 90, 60], [100, 30, 120, 110], [0, 0, 160, 50]]
KINDS = ["pole", "tree", "person", "wall"]


def test_perfect_detector_returns_the_labelled_boxes():
    dets = TruthDetector().detect(_frame(BOXES, KINDS), np.random.default_rng(0))
    assert [d.name for d in dets] == ["pole", "tree", "person"]  # walls are never labelled
    assert [d.cls for d in dets] == [DETECTOR_CLASSES[k] for k in ("pole", "tree", "person")]
    assert all(isinstance(d, Detection) and d.conf == 1.0 for d in dets)
    assert np.allclose([d.xyxy for d in dets], BOXES[:3])


def test_recall_drops_boxes_at_its_rate():
    rng = np.random.default_rng(1)
    frame = _frame(BOXES[:3] * 10, KINDS[:3] * 10)
    kept = [len(TruthDetector(recall=0.7).detect(frame, rng)) for _ in range(400)]
    assert np.mean(kept) / 30 == pytest.approx(0.7, abs=0.02)
    assert TruthDetector(recall=0.0).detect(frame, rng) == []


def test_box_jitter_scales_with_the_box_and_stays_in_the_image():
    rng = np.random.default_rng(2)
    frame = _frame([[40, 20, 80, 100]], ["pole"])
    boxes = np.array([TruthDetector(box_jitter=0.05).detect(frame, rng)[0].xyxy for _ in range(2000)])
    err = boxes - np.array([40, 20, 80, 100])
    # σ = 5 % of the width (40 px) on x edges, of the height (80 px) on y edges.
    assert err.std(0) == pytest.approx([2.0, 4.0, 2.0, 4.0], rel=0.08)
    assert abs(err.mean()) < 0.2
    edge = _frame([[0, 0, 20, 120]], ["tree"])
    jittered = np.array([d.xyxy for _ in range(200) for d in TruthDetector(box_jitter=0.3).detect(edge, rng)])
    assert jittered.min() >= 0 and jittered[:, [0, 2]].max() <= 160 and jittered[:, [1, 3]].max() <= 120
    assert np.all(jittered[:, 2] >= jittered[:, 0]) and np.all(jittered[:, 3] >= jittered[:, 1])


def test_false_positives_arrive_at_their_rate():
    rng = np.random.default_rng(3)
    det = TruthDetector(false_positives=1.5)
    counts, names = [], set()
    for _ in range(600):
        out = det.detect(_frame([], []), rng)
        counts.append(len(out))
        names |= {d.name for d in out}
        assert all(d.conf == 0.5 for d in out)
    assert np.mean(counts) == pytest.approx(1.5, abs=0.12)
    assert names == set(DETECTOR_CLASSES)


def test_min_side_drops_small_boxes():
    dets = TruthDetector(min_side_px=25).detect(_frame(BOXES, KINDS), np.random.default_rng(0))
    assert [d.name for d in dets] == ["tree"]  # the 20 px wide pole and person go


def test_detector_validation():
    with pytest.raises(ValueError, match="recall"):
        TruthDetector(recall=1.2)
    with pytest.raises(ValueError, match="box_jitter"):
        TruthDetector(box_jitter=-0.1)
    with pytest.raises(ValueError, match="dropout"):
        TruthDepth(dropout=2.0)
    with pytest.raises(ValueError, match="disparity_sigma"):
        TruthDepth(disparity_sigma=float("nan"))


def test_clean_depth_is_the_truth_with_the_sky_invalid():
    depth = np.array([[2.0, np.inf], [7.5, 30.0]])
    out = noisy_depth(depth, 350.0, 0.12, 0.0, 0.0, np.random.default_rng(0))
    assert out.dtype == np.float32 and np.isnan(out[0, 1])
    assert np.allclose(out[[0, 1, 1], [0, 0, 1]], [2.0, 7.5, 30.0])


def test_disparity_noise_is_gaussian_in_disparity_and_quantised():
    rng = np.random.default_rng(4)
    f, b, z = 350.0, 0.12, 6.0
    out = noisy_depth(np.full((300, 300), z), f, b, 0.5, 0.0, rng).astype(np.float64)
    d = f * b / out
    assert np.allclose(d * 16, np.round(d * 16), atol=1e-3)  # SGBM's 1/16 px steps
    assert (d - f * b / z).std() == pytest.approx(np.sqrt(0.5**2 + 1 / 16**2 / 12), rel=0.03)
    assert abs((d - f * b / z).mean()) < 0.01
    # The depth error grows as Z²: σ_Z ≈ Z²·σ_d / (f·B) to first order.
    near = noisy_depth(np.full((300, 300), 2.0), f, b, 0.5, 0.0, rng)
    ratio = np.nanstd(out) / np.nanstd(near)
    assert ratio == pytest.approx((6.0 / 2.0) ** 2, rel=0.15)


def test_dropout_loses_its_share_of_pixels():
    out = noisy_depth(np.full((200, 200), 5.0), 350.0, 0.12, 0.0, 0.2, np.random.default_rng(5))
    assert np.isnan(out).mean() == pytest.approx(0.2, abs=0.01)
    assert np.all(out[np.isfinite(out)] == 5.0)


def test_sgbm_depth_ranges_a_textured_scene():
    rig = StereoRig().scaled(320, 240)
    obstacles = [wall(0.0, 6.0, 10.0, 4.0, 0.3), pole(-0.8, 4.0, 0.2, 5.0)]
    frame = render_stereo(obstacles, rig, Pose(0.0, 0.0, 2.0, 0.0), seed=0)
    sgbm = SGBMDepth().depth(frame, rig, np.random.default_rng(0))
    assert sgbm.shape == frame.depth.shape
    on_wall = frame.instance == 1
    valid = on_wall & np.isfinite(sgbm)
    assert valid.sum() > 0.6 * on_wall.sum()
    rel = np.abs(sgbm[valid] - frame.depth[valid]) / frame.depth[valid]
    assert np.median(rel) < 0.03


def test_perception_combines_a_detector_and_a_depth_source():
    frame = _frame(BOXES, KINDS)
    p = FlightPerception(TruthDetector(recall=0.9), TruthDepth(0.25, 0.1))
    assert not p.needs_images and "recall 0.9" in p.label and "0.25 px" in p.label
    dets, depth = p(frame, RIG, np.random.default_rng(0))
    assert depth.shape == (120, 160) and all(d.name != "wall" for d in dets)
    calls = []

    def model(image):
        calls.append(image.shape)
        return [Detection([1, 2, 3, 4], 0.9, 0, "pole")]

    real = image_perception(model, "toy")
    assert real.needs_images and isinstance(real.detector, ImageDetector) and isinstance(real.depth, SGBMDepth)
    shaded = render_stereo([person(0.0, 5.0), tree(2.0, 9.0)], RIG, Pose(0.0, 0.0, 2.0, 0.0))
    dets, depth = real(shaded, RIG, np.random.default_rng(0))
    assert calls == [(120, 160, 3)] and dets[0].name == "pole" and depth.shape == (120, 160)


def test_texture_mask_drops_sgbm_matches_on_the_sky():
    """The pipeline's SGBM leaves the untextured sky unmatched; plain SGBM matches it, often near."""
    rig = StereoRig().scaled(320, 240)
    frame = render_stereo([tree(-1.0, 6.0, 5.0, 0.2, 1.2), pole(1.0, 8.0, 0.2, 5.0)], rig, Pose(0.0, 0.0, 2.0, 0.0))
    sky = ~np.isfinite(frame.depth)
    assert default_sgbm(rig_calibration(rig)).min_texture > 0
    plain = SGBMDepth(min_texture=0.0).depth(frame, rig, np.random.default_rng(0))
    masked = SGBMDepth().depth(frame, rig, np.random.default_rng(0))
    near_sky = [np.mean(np.isfinite(d[sky]) & (d[sky] < 10)) for d in (plain, masked)]
    assert near_sky[0] > 0.1 and near_sky[1] < 0.5 * near_sky[0]  # arbitrary matches on the sky, mostly masked
    kept = np.isfinite(masked)
    assert np.array_equal(masked[kept], plain[kept])  # the mask only removes
    assert kept[frame.instance > 0].mean() > 0.4  # the textured obstacles keep most of their depth
    with pytest.raises(ValueError, match="min_texture"):
        SGBMDepth(min_texture=-1.0).depth(frame, rig, np.random.default_rng(0))
