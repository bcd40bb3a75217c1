"""DetectionMetrics: reference-fixture parity, size buckets, inputs, curves, OBB twin."""

import math

import numpy as np
import pytest
import torch

from uadlib.core.boxes import xyxy2xywh
from uadlib.metrics import DetectionMetrics, OBBMetrics, format_table


def test_reference_fixture_parity(reference):
    ref = reference("metrics_det.pt")
    m = DetectionMetrics(int(ref["nc"]))
    for im in ref["images"]:
        m.update(im["pred_boxes"], im["pred_conf"], im["pred_cls"], im["gt_boxes"], im["gt_cls"])
    r = m.compute()
    for key in ("map50", "map50_95", "mp", "mr"):
        assert r[key] == pytest.approx(float(ref[key]), abs=1e-6), key
    for key in ("per_class_ap50", "per_class_ap50_95"):
        assert np.allclose(r[key], ref[key].numpy(), atol=1e-6, rtol=0), key


def test_numpy_and_torch_inputs_agree_and_reset():
    rng = np.random.default_rng(0)
    m_np, m_t = DetectionMetrics(3), DetectionMetrics(3)
    for _ in range(5):
        gt = rng.uniform(0, 50, (6, 2))
        gt = np.concatenate((gt, gt + rng.uniform(5, 60, (6, 2))), 1).astype(np.float32)
        pred = gt[rng.integers(0, 6, 10)] + rng.normal(0, 3, (10, 4)).astype(np.float32)
        conf, pc, gc = rng.random(10), rng.integers(0, 3, 10), rng.integers(0, 3, 6)
        m_np.update(pred, conf, pc, gt, gc)
        m_t.update(
            torch.from_numpy(pred),
            torch.from_numpy(conf),
            torch.from_numpy(pc).float(),
            torch.from_numpy(gt),
            torch.from_numpy(gc),
        )
    a, b = m_np.compute(), m_t.compute()
    assert a["map50_95"] == b["map50_95"] and np.array_equal(a["confusion_matrix"], b["confusion_matrix"])
    assert a["n_images"] == 5
    m_np.reset()
    assert m_np.compute()["map50"] == 0.0 and m_np.compute()["n_images"] == 0


def test_images_without_gt_or_detections():
    m = DetectionMetrics(2)
    m.update(np.zeros((0, 4)), [], [], np.array([[0, 0, 10, 10]]), [1])  # a miss
    m.update(np.array([[0, 0, 10, 10]]), [0.9], [1], np.zeros((0, 4)), [])  # a false alarm
    m.update([], [], [], [], [])
    r = m.compute()
    assert r["n_images"] == 3 and r["instances"].tolist() == [0, 1]
    assert r["map50"] == 0.0 and r["mr"] == 0.0
    assert r["confusion_matrix"][2, 1] == 1 and r["confusion_matrix"][1, 2] == 1


def test_bad_inputs_raise_clearly():
    m = DetectionMetrics(2)
    box = np.array([[0, 0, 1, 1.0]])
    with pytest.raises(ValueError, match=r"pred_boxes must have shape \(N, 4\)"):
        m.update(np.zeros((1, 5)), [0.5], [0], box, [0])
    with pytest.raises(ValueError, match=r"gt_cls must hold integer class ids in \[0, 2\)"):
        m.update(box, [0.5], [0], box, [2])
    with pytest.raises(ValueError, match="pred_conf has 2 entries"):
        m.update(box, [0.5, 0.4], [0], box, [0])
    with pytest.raises(ValueError, match="NaN"):
        m.update(np.array([[0, 0, np.nan, 1]]), [0.5], [0], box, [0])
    with pytest.raises(ValueError, match="names"):
        DetectionMetrics(2, names=["a"])


def _square(cx, cy, side):
    return [cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2]


def test_size_buckets_coco_style():
    # small GT (10x10) found; large GT (100x100) found by a medium-sized detection (80x80, IoU 0.64:
    # a TP at thresholds 0.50, 0.55, 0.60 only), ranked first
    gt = np.array([_square(20, 20, 10), _square(300, 300, 100)], dtype=np.float32)
    pred = np.array([_square(300, 300, 80), _square(20, 20, 10)], dtype=np.float32)
    m = DetectionMetrics(1)
    m.update(pred, [0.95, 0.9], [0, 0], gt, [0, 0])
    r = m.compute()
    # small: the detection matched to the large GT is ignored, not a FP (and ignored where it is
    # unmatched, its own area being medium)
    assert r["ap_small"] == pytest.approx(0.995)
    assert r["ap_large"] == pytest.approx(3 * 0.995 / 10)
    assert math.isnan(r["ap_medium"])  # no medium ground truth
    # a small FP ranked first hurts the small bucket only
    m.update(np.array([_square(500, 500, 8)]), [0.99], [0], np.zeros((0, 4)), [])
    r = m.compute()
    assert r["ap_small"] == pytest.approx(0.4975)
    assert r["ap_large"] == pytest.approx(3 * 0.995 / 10)


def test_curves_and_table():
    gt = np.array([_square(20, 20, 10), _square(60, 60, 20)], dtype=np.float32)
    m = DetectionMetrics(2, names=["car", "tree"])
    m.update(gt, [0.9, 0.4], [0, 1], gt, [0, 1])
    r = m.compute()
    c = r["curves"]
    assert c["precision"].shape == (2, 1000) and c["pr_precision"].shape == (2, 1000)
    assert c["classes"].tolist() == [0, 1]
    # recall of class 1 is 0 above its only detection's confidence and 1 below it
    assert c["recall"][1, 500] == 0.0 and c["recall"][1, 300] == 1.0
    text = format_table(r)
    assert "car" in text and "tree" in text and text.splitlines()[1].split()[0] == "all"


def test_plots_write_png(tmp_path):
    pytest.importorskip("matplotlib")
    gt = np.array([_square(20, 20, 10), _square(60, 60, 20)], dtype=np.float32)
    m = DetectionMetrics(2, names=["car", "tree"])
    m.update(gt, [0.9, 0.4], [0, 1], gt, [0, 1])
    paths = m.plot(tmp_path)
    assert {p.name for p in paths} == {
        "PR_curve.png",
        "F1_curve.png",
        "P_curve.png",
        "R_curve.png",
        "confusion_matrix.png",
        "confusion_matrix_normalized.png",
    }
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _xyxy_to_xywhr(boxes):
    xywh = xyxy2xywh(boxes)
    return np.concatenate((xywh, np.zeros((len(boxes), 1), dtype=boxes.dtype)), 1)


def test_obb_axis_aligned_equals_detection_metrics():
    rng = np.random.default_rng(3)
    det, obb = DetectionMetrics(2), OBBMetrics(2)
    for _ in range(6):
        gt = rng.uniform(0, 80, (5, 2))
        gt = np.concatenate((gt, gt + rng.uniform(4, 40, (5, 2))), 1)
        pred = gt[rng.integers(0, 5, 9)] + rng.normal(0, 2, (9, 4))
        conf, pc, gc = rng.random(9), rng.integers(0, 2, 9), rng.integers(0, 2, 5)
        det.update(pred, conf, pc, gt, gc)
        obb.update(_xyxy_to_xywhr(pred), conf, pc, _xyxy_to_xywhr(gt), gc)
    a, b = det.compute(), obb.compute()
    for key in ("map50", "map50_95", "mp", "mr"):
        assert a[key] == pytest.approx(b[key], abs=1e-9), key


def test_obb_rotation_and_probiou_option():
    gt = np.array([[50, 50, 40, 10, 0.5]])
    turned = np.array([[50, 50, 40, 10, 0.5 + math.pi / 2]])  # polygon IoU 1/7
    for iou in ("polygon", "probiou"):
        m = OBBMetrics(1, iou=iou)
        m.update(gt, [0.9], [0], gt, [0])
        assert m.compute()["map50_95"] == pytest.approx(0.995, abs=1e-6)
    m = OBBMetrics(1)
    m.update(turned, [0.9], [0], gt, [0])
    assert m.compute()["map50"] == 0.0
    m = OBBMetrics(1, iou_thresholds=[0.1])
    m.update(turned, [0.9], [0], gt, [0])
    assert m.compute()["map50"] == pytest.approx(0.995)  # IoU 1/7 >= 0.1
    with pytest.raises(ValueError, match=r"\(N, 5\)"):
        OBBMetrics(1).update(np.zeros((1, 4)), [0.5], [0], gt, [0])
    with pytest.raises(ValueError, match="polygon"):
        OBBMetrics(1, iou="giou")


def test_threshold_boundary_in_float32_and_float64():
    # IoU 0.55000000 6 (float64) must pass the threshold 0.55 even when it was given as a float32
    # tensor (0.5500000119...); in float32 the same boxes give IoU float32(0.55), which passes too
    gt = np.array([[0, 0, 10, 10]])
    pred = np.array([[0, 0, 10, 5.50000006]])
    for dtype in (np.float32, np.float64):
        m = DetectionMetrics(1, iou_thresholds=torch.tensor([0.55]))
        m.update(pred.astype(dtype), [0.9], [0], gt.astype(dtype), [0])
        assert m.compute()["map50"] == pytest.approx(0.995), dtype


def test_import_does_not_load_matplotlib():
    import subprocess
    import sys

    code = "import sys, uadlib.metrics; assert 'matplotlib' not in sys.modules"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True).returncode == 0
