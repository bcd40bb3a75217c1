"""Confusion matrix: [predicted, true] with background last, conf 0.25 / IoU 0.45 cuts."""

import numpy as np
import pytest

from uadlib.metrics import ConfusionMatrix, DetectionMetrics


def test_hand_built_image():
    gt = np.array([[0, 0, 10, 10], [20, 0, 30, 10], [40, 0, 50, 10], [60, 0, 70, 10]], dtype=np.float32)
    gt_cls = [0, 1, 2, 2]
    pred = np.array(
        [
            [0, 0, 10, 10],  # class 0 on GT 0: correct
            [20, 0, 30, 10],  # class 2 on GT 1 (class 1): confusion
            [1, 0, 11, 10],  # class 0 on GT 0 again, lower IoU: duplicate -> false alarm
            [80, 0, 90, 10],  # class 1 on nothing: false alarm
            [40, 0, 50, 10],  # class 2 on GT 2 but conf 0.2 <= 0.25: dropped, so GT 2 is missed
        ],
        dtype=np.float32,
    )
    # GT 3 has no detection: missed
    m = DetectionMetrics(3)
    m.update(pred, [0.9, 0.8, 0.7, 0.6, 0.2], [0, 2, 0, 1, 2], gt, gt_cls)
    cm = m.compute()["confusion_matrix"]
    expected = np.zeros((4, 4), dtype=int)
    expected[0, 0] = 1  # correct
    expected[2, 1] = 1  # predicted 2, true 1
    expected[0, 3] = 1  # duplicate class-0 detection -> background column
    expected[1, 3] = 1  # detection on nothing
    expected[3, 2] = 2  # both class-2 GTs missed
    assert np.array_equal(cm, expected)
    assert cm[:, :3].sum(0).tolist() == [1, 1, 2]  # column sums = GT counts


def test_iou_cut_is_strict_and_class_agnostic():
    cmx = ConfusionMatrix(2, conf=0.25, iou_thres=0.5)
    iou = np.array([[0.5, 0.51]])
    # IoU exactly 0.5 does not pass "> 0.5"; the other detection (class 1) matches the class-0 GT
    cmx.process(iou, np.array([0.9, 0.3]), np.array([0, 1]), np.array([0]))
    assert cmx.matrix.tolist() == [[0, 0, 1], [1, 0, 0], [0, 0, 0]]
    tp, fp = cmx.tp_fp()
    assert tp.tolist() == [0, 0] and fp.tolist() == [1, 1]
    assert cmx.normalized()[:, 0].tolist() == pytest.approx([0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="nc"):
        ConfusionMatrix(0)
