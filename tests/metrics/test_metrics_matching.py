"""Vectorised matching against naive per-detection loops written from the two rules."""

import numpy as np
import pytest

from uadlib.metrics import DetectionMetrics, match_detections, match_greedy, match_yolo

THR = np.linspace(0.5, 0.95, 10).astype(np.float32)


def naive_yolo(iou, gt_cls, pred_cls, thresholds):
    """Each detection proposes its best same-class GT; each GT accepts its first proposer."""
    n_gt, n_det = iou.shape
    out = np.full((n_det, len(thresholds)), -1)
    for j, t in enumerate(thresholds):
        proposals = {}
        for d in range(n_det):
            best, best_iou = -1, -1.0
            for g in range(n_gt):
                v = iou[g, d] if gt_cls[g] == pred_cls[d] else 0.0
                if v > best_iou:
                    best, best_iou = g, v
            if best >= 0 and best_iou >= t:
                proposals.setdefault(best, []).append(d)
        for g, dets in proposals.items():
            out[dets[0], j] = g
    return out


def naive_greedy(iou, gt_cls, pred_cls, thresholds):
    """Pairs in descending IoU (ties: lower detection, then lower GT), taken when both are free."""
    n_gt, n_det = iou.shape
    out = np.full((n_det, len(thresholds)), -1)
    for j, t in enumerate(thresholds):
        pairs = sorted(
            (-iou[g, d], d, g) for g in range(n_gt) for d in range(n_det) if gt_cls[g] == pred_cls[d] and iou[g, d] >= t
        )
        used_g, used_d = set(), set()
        for _, d, g in pairs:
            if g not in used_g and d not in used_d:
                used_g.add(g)
                used_d.add(d)
                out[d, j] = g
    return out


def random_image(seed):
    rng = np.random.default_rng(seed)
    n_gt, n_det = rng.integers(0, 12), rng.integers(0, 30)
    # quantised IoUs give exact ties; many values around the thresholds
    iou = (rng.integers(0, 21, (n_gt, n_det)) / 20).astype(np.float32)
    iou[rng.random((n_gt, n_det)) < 0.4] = 0
    return iou, rng.integers(0, 3, n_gt), rng.integers(0, 3, n_det)


@pytest.mark.parametrize("seed", range(60))
def test_vectorised_equals_naive(seed):
    iou, gc, pc = random_image(seed)
    assert np.array_equal(match_yolo(iou, gc, pc, THR), naive_yolo(iou, gc, pc, THR))
    assert np.array_equal(match_greedy(iou, gc, pc, THR), naive_greedy(iou, gc, pc, THR))


def test_rules_differ_as_documented():
    # one GT; det 0 (IoU 0.6) comes first in input order, det 1 overlaps more (IoU 0.9)
    iou = np.array([[0.6, 0.9]], dtype=np.float32)
    cls0, cls00 = np.array([0]), np.array([0, 0])
    yolo = match_yolo(iou, cls0, cls00, np.array([0.5, 0.7], dtype=np.float32))
    greedy = match_greedy(iou, cls0, cls00, np.array([0.5, 0.7], dtype=np.float32))
    assert yolo.tolist() == [[0, -1], [-1, 0]]  # at 0.7 det 0 no longer proposes
    assert greedy.tolist() == [[-1, -1], [0, 0]]


def test_rejected_detection_does_not_try_second_best():
    # GTs [0,0,10,10] and [3,0,13,10]; det 0 = GT 0, det 1 = [1,0,11,10]
    iou = np.array([[1.0, 90 / 110], [70 / 130, 80 / 120]], dtype=np.float32)
    gc, pc = np.array([0, 0]), np.array([0, 0])
    assert match_yolo(iou, gc, pc, THR[:1]).tolist() == [[0], [-1]]
    assert match_greedy(iou, gc, pc, THR[:1]).tolist() == [[0], [1]]


def test_classes_never_match_across():
    iou = np.ones((1, 1), dtype=np.float32)
    assert match_detections(iou, np.array([0]), np.array([1]), THR).max() == -1
    with pytest.raises(ValueError, match="matching method"):
        match_detections(iou, np.array([0]), np.array([0]), THR, "hungarian")


def test_metrics_greedy_option_and_threshold_validation():
    gt = np.array([[0, 0, 10, 10], [3, 0, 13, 10]], dtype=np.float32)
    pred = np.array([[0, 0, 10, 10], [1, 0, 11, 10]], dtype=np.float32)
    rates = {}
    for rule in ("yolo", "greedy"):
        m = DetectionMetrics(1, matching=rule, iou_thresholds=[0.5])
        m.update(pred, [0.9, 0.8], [0, 0], gt, [0, 0])
        rates[rule] = m.compute()["mr"]
    assert rates == {"yolo": pytest.approx(0.5), "greedy": pytest.approx(1.0)}
    with pytest.raises(ValueError, match="iou_thresholds"):
        DetectionMetrics(1, iou_thresholds=[0.0, 0.5])
    with pytest.raises(ValueError, match="matching"):
        DetectionMetrics(1, matching="best")
