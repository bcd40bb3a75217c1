"""AP on tiny hand-computed cases, both integrations, ties, empty input, a class without GT."""

import numpy as np
import pytest
import torch

from uadlib.metrics import DetectionMetrics, average_precision, smooth

GT = np.array([[0, 0, 10, 10], [20, 20, 30, 30]], dtype=np.float32)
FAR = np.array([[100, 100, 110, 110]], dtype=np.float32)  # overlaps nothing


def _run(pred_boxes, conf, pred_cls, gt_boxes, gt_cls, nc=1, **kw):
    m = DetectionMetrics(nc, **kw)
    m.update(pred_boxes, conf, pred_cls, gt_boxes, gt_cls)
    return m.compute()


# Trapezoid rule (default): the envelope is sampled at r = 0, 0.01, ..., 1 and the sample at the
# final recall (here r = 1) is 0, so a curve at precision p up to recall 1 scores
# 0.99 p + 0.01 (p + 0) / 2 = 0.995 p. COCO: the mean of the 101 samples, here p.


def test_perfect_detections():
    r = _run(GT, [0.9, 0.8], [0, 0], GT, [0, 0])
    assert r["map50"] == pytest.approx(0.995) and r["map50_95"] == pytest.approx(0.995)
    assert r["mp"] == pytest.approx(1.0) and r["mr"] == pytest.approx(1.0) and r["f1"] == pytest.approx(1.0)
    coco = _run(GT, [0.9, 0.8], [0, 0], GT, [0, 0], ap_method="coco")
    assert coco["map50"] == pytest.approx(1.0) and coco["map50_95"] == pytest.approx(1.0)


def test_no_detections():
    r = _run(np.zeros((0, 4)), [], [], GT, [0, 0])
    assert r["map50"] == 0.0 and r["map50_95"] == 0.0 and r["mp"] == 0.0 and r["mr"] == 0.0
    assert r["per_class_ap50"].tolist() == [0.0]


def test_one_fp_ranked_before_one_tp():
    # recall (0, 1), precision (0, 1/2); envelope 1/2 on [0, 1): trapezoid 0.99 * 0.5 + 0.0025
    boxes = np.concatenate((FAR, GT[:1]))
    r = _run(boxes, [0.9, 0.8], [0, 0], GT[:1], [0])
    assert r["map50"] == pytest.approx(0.4975)
    assert _run(boxes, [0.9, 0.8], [0, 0], GT[:1], [0], ap_method="coco")["map50"] == pytest.approx(0.5)
    # the other order: recall (1, 1), precision (1, 1/2), envelope 1 on [0, 1)
    assert _run(boxes, [0.8, 0.9], [0, 0], GT[:1], [0])["map50"] == pytest.approx(0.995)


def test_tied_confidence_is_one_step_and_order_free():
    # TP and FP at the same confidence enter together: one point (recall 1, precision 1/2);
    # the interpolated curve is 1 - r / 2 on [0, 1), 0 at r = 1:
    # integral of 1 - r/2 over [0, 0.99] + last trapezoid (0.505 + 0) / 2 * 0.01
    expected = 0.99 - 0.25 * 0.99**2 + 0.505 * 0.005
    for boxes in (np.concatenate((FAR, GT[:1])), np.concatenate((GT[:1], FAR))):
        r = _run(boxes, [0.7, 0.7], [0, 0], GT[:1], [0])
        assert r["map50"] == pytest.approx(expected)
        assert _run(boxes, [0.7, 0.7], [0, 0], GT[:1], [0], ap_method="coco")["map50"] == pytest.approx(0.5)


def test_class_without_ground_truth_is_left_out():
    boxes = np.concatenate((GT, FAR))
    r = _run(boxes, [0.9, 0.8, 0.95], [0, 0, 1], GT, [0, 0], nc=2)
    assert np.isnan(r["per_class_ap50"][1]) and np.isnan(r["per_class_p"][1])
    assert r["map50"] == pytest.approx(0.995) and r["mp"] == pytest.approx(1.0)
    assert r["instances"].tolist() == [2, 0] and r["images"].tolist() == [1, 0]


def test_ap50_95_counts_thresholds_passed():
    # IoU 0.72: a TP at 0.50 ... 0.70 (5 of the 10 thresholds), a FP at 0.75 ... 0.95
    r = _run(np.array([[0, 0, 10, 7.2]]), [0.9], [0], GT[:1], [0])
    assert r["per_class_ap"][0].tolist() == pytest.approx([0.995] * 5 + [0.0] * 5)
    assert r["map50_95"] == pytest.approx(0.4975)


def test_average_precision_direct():
    assert average_precision(np.array([]), np.array([])) == 0.0
    # recall 0.5 reached at precision 1, then nothing: samples 1 for r < 0.5, 0 from r = 0.5 on
    assert average_precision(np.array([0.5]), np.array([1.0])) == pytest.approx(0.49 + 0.005)
    assert average_precision(np.array([0.5]), np.array([1.0]), "coco") == pytest.approx(51 / 101)
    with pytest.raises(ValueError, match="AP method"):
        average_precision(np.array([1.0]), np.array([1.0]), "voc")


def test_smooth_box_filter():
    y = np.zeros(1000)
    y[500] = 101.0
    s = smooth(y)  # 101-sample window
    assert s.shape == (1000,) and s[450:551].tolist() == pytest.approx([1.0] * 101)
    assert s[449] == 0 and s[551] == 0
    assert smooth(np.full(1000, 0.3)).tolist() == pytest.approx([0.3] * 1000)


def test_f1_optimal_confidence_and_tensor_inputs():
    # two TPs at 0.9 and 0.6, one FP at 0.8: F1 is best once both TPs are in (P 2/3, R 1) ...
    boxes = np.concatenate((GT[:1], FAR, GT[1:]))
    r = _run(
        torch.from_numpy(boxes),
        torch.tensor([0.9, 0.8, 0.6]),
        torch.tensor([0, 0, 0]),
        torch.from_numpy(GT),
        torch.tensor([0.0, 0.0]),
    )
    assert r["mr"] == pytest.approx(1.0) and r["mp"] == pytest.approx(2 / 3)
    assert r["conf_threshold"] <= 0.6
    assert r["f1"] == pytest.approx(0.8)
