"""numpy NMS and IoU agree with the torch ones in uadlib.ops, on random and adversarial inputs."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import torch

from uadlib import ops
from uadlib.runtime import RuntimeInputError

# the packages re-export functions named like these modules, so fetch the modules themselves
torch_nms_mod = importlib.import_module("uadlib.ops.nms")
np_nms = importlib.import_module("uadlib.runtime.nms")
np_iou = importlib.import_module("uadlib.runtime.iou")
np_poly = importlib.import_module("uadlib.runtime.polygon")


def _prediction(rng, b=2, nc=4, a=600, obb=False, size=320.0, score_pow=2.0):
    """A canonical (B, 4 + nc [+ 1], A) output: boxes clustered so that many overlap."""
    c = 4 + nc + int(obb)
    p = np.zeros((b, c, a), np.float32)
    centres = rng.uniform(0, size, (b, 2, 12))
    pick = rng.integers(0, 12, (b, a))
    p[:, 0:2] = np.take_along_axis(centres, pick[:, None, :], 2) + rng.normal(0, 6, (b, 2, a))
    p[:, 2:4] = rng.uniform(2, 60, (b, 2, a))
    p[:, 4 : 4 + nc] = rng.uniform(0, 1, (b, nc, a)) ** score_pow
    if obb:
        p[:, -1] = rng.uniform(-np.pi / 4, 3 * np.pi / 4, (b, a))
    return p


def _assert_same(got: list[np.ndarray], want: list[torch.Tensor], exact: bool = True):
    assert len(got) == len(want)
    for g, w in zip(got, want):
        w = w.numpy()
        assert g.shape == w.shape, (g.shape, w.shape)
        if exact:
            np.testing.assert_array_equal(g, w)
        else:
            np.testing.assert_allclose(g, w, rtol=0, atol=1e-5)


def _both(p: np.ndarray, obb: bool, **kw):
    if obb:
        return np_nms.non_max_suppression_obb(p, **kw), torch_nms_mod.non_max_suppression_obb(torch.from_numpy(p), **kw)
    return np_nms.non_max_suppression(p, **kw), torch_nms_mod.non_max_suppression(torch.from_numpy(p), **kw)


OPTIONS = [
    dict(),
    dict(agnostic=True),
    dict(multi_label=True),
    dict(multi_label=True, agnostic=True),
    dict(classes=[1, 3]),
    dict(max_det=7),
    dict(max_nms=50),
    dict(conf_thres=0.0, iou_thres=0.3),
    dict(iou_thres=1.0),
    dict(iou_thres=0.0),
]


@pytest.mark.parametrize("kw", OPTIONS, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items()) or "default")
@pytest.mark.parametrize("obb", [False, True], ids=["detect", "obb"])
def test_postprocess_matches_torch(kw, obb):
    p = _prediction(np.random.default_rng(len(str(kw)) + obb), obb=obb)
    got, want = _both(p, obb, **kw)
    _assert_same(got, want)
    assert any(len(g) > 1 for g in got) or kw.get("max_det", 2) < 2


def test_obb_polygon_iou_matches_torch():
    p = _prediction(np.random.default_rng(5), obb=True, a=300)
    got = np_nms.non_max_suppression_obb(p, iou_thres=0.4, iou="polygon")
    want = torch_nms_mod.non_max_suppression_obb(torch.from_numpy(p), iou_thres=0.4, iou="polygon")
    _assert_same(got, want)


def test_more_candidates_than_a_chunk_match_torch():
    """3,000 candidates: the chunked greedy pass (chunk 512) against torch's (chunk 256)."""
    p = _prediction(np.random.default_rng(6), b=1, nc=2, a=3000, score_pow=0.2)
    for kw in (dict(max_det=3000), dict(max_det=3000, agnostic=True)):
        got, want = _both(p, False, conf_thres=0.05, iou_thres=0.5, **kw)
        _assert_same(got, want)
        assert len(got[0]) > 600


def test_many_classes_match_torch():
    p = _prediction(np.random.default_rng(7), nc=80, a=800, score_pow=4.0)
    for kw in (dict(), dict(multi_label=True, conf_thres=0.5)):
        got, want = _both(p, False, **kw)
        _assert_same(got, want)


@pytest.mark.parametrize("obb", [False, True], ids=["detect", "obb"])
def test_score_ties_keep_the_lower_index(obb):
    """Equal scores everywhere: the greedy pass visits them in index order, as the torch one does."""
    p = _prediction(np.random.default_rng(8), obb=obb, a=400)
    p[:, 4 : -1 if obb else None] = 0.5
    p[:, 4, ::3] = 0.75
    for kw in (dict(), dict(multi_label=True), dict(agnostic=True)):
        got, want = _both(p, obb, conf_thres=0.25, **kw)
        _assert_same(got, want)


@pytest.mark.parametrize("obb", [False, True], ids=["detect", "obb"])
def test_identical_boxes_all_suppressed_but_one(obb):
    p = np.zeros((1, 6 + obb, 50), np.float32)
    p[0, :4] = np.array([[100], [80], [40], [20]], np.float32)
    p[0, 4] = np.linspace(0.3, 0.9, 50)
    got, want = _both(p, obb)
    _assert_same(got, want)
    assert len(got[0]) == 1 and got[0][0, -2] == pytest.approx(0.9)


@pytest.mark.parametrize("obb", [False, True], ids=["detect", "obb"])
def test_zero_area_boxes(obb):
    p = _prediction(np.random.default_rng(9), obb=obb, a=300)
    p[:, 2, ::2] = 0.0  # zero width
    p[:, 3, ::5] = 0.0  # zero height
    got, want = _both(p, obb, iou_thres=0.5)
    _assert_same(got, want)


@pytest.mark.parametrize("obb", [False, True], ids=["detect", "obb"])
def test_nan_scores_and_boxes(obb):
    """NaN scores never become candidates; a NaN box neither suppresses nor is suppressed (as in torch)."""
    p = _prediction(np.random.default_rng(10), obb=obb, a=300)
    p[:, 4, ::7] = np.nan
    p[:, 5, ::11] = np.nan
    p[:, 0, 3::13] = np.nan
    for kw in (dict(), dict(multi_label=True)):
        got, want = _both(p, obb, **kw)
        _assert_same(got, want)


@pytest.mark.parametrize("obb", [False, True], ids=["detect", "obb"])
def test_empty_inputs(obb):
    for a in (0, 5):
        p = np.zeros((2, 6 + obb, a), np.float32)  # no anchors, or all scores 0
        got, want = _both(p, obb)
        _assert_same(got, want)
        assert all(g.shape == (0, 6 + obb) for g in got)


def test_box_iou_is_bitwise_the_torch_one():
    rng = np.random.default_rng(11)
    xy = rng.uniform(0, 300, (200, 2)).astype(np.float32)
    boxes = np.concatenate((xy, xy + rng.uniform(0, 80, (200, 2)).astype(np.float32)), 1)
    boxes[::9, 2] = boxes[::9, 0]  # zero width
    got = np_iou.box_iou(boxes[:120], boxes)
    want = ops.box_iou(torch.from_numpy(boxes[:120]), torch.from_numpy(boxes)).numpy()
    np.testing.assert_array_equal(got, want)


def test_probiou_and_polygon_iou_match_torch():
    rng = np.random.default_rng(12)
    b = np.concatenate(
        (rng.uniform(0, 100, (150, 2)), rng.uniform(0.5, 40, (150, 2)), rng.uniform(-1, 3, (150, 1))), 1
    ).astype(np.float32)
    b[::10, 2] = 0.0
    tb = torch.from_numpy(b)
    got, want = np_iou.pairwise_probiou(b, b), ops.pairwise_probiou(tb, tb).numpy()
    # a box with itself is ill-conditioned in float32 (1 - exp(-1e-7) cancels; for zero-width boxes
    # det(Sigma1 + Sigma2) is rounding noise): there the two libraries' exp kernels and operation
    # fusion disagree, so compare it only where it decides NMS, above any useful threshold
    off = ~np.eye(len(b), dtype=bool)
    np.testing.assert_allclose(got[off], want[off], atol=2e-6)
    sized = b[:, 2] > 0
    assert (np.diag(got)[sized] > 0.99).all() and (np.diag(want)[sized] > 0.99).all()
    b64, tb64 = b.astype(np.float64), torch.from_numpy(b.astype(np.float64))
    np.testing.assert_allclose(np_iou.pairwise_probiou(b64, b64), ops.pairwise_probiou(tb64, tb64).numpy(), atol=1e-12)
    want = ops.pairwise_polygon_iou(tb64, tb64).numpy()
    np.testing.assert_allclose(np_poly.pairwise_polygon_iou(b64, b64), want, atol=1e-6)


def test_polygon_iou_analytic_cases():
    boxes = np.array(
        [
            [0, 0, 10, 10, 0],
            [10, 0, 10, 10, 0],
            [5, 0, 10, 10, 0],
            [0, 0, 10, 10, np.pi / 2],
            [0, 0, 10, 10, np.pi / 4],
            [0, 0, 0, 10, 0.3],
        ]
    )
    iou = np_poly.pairwise_polygon_iou(boxes, boxes)
    assert iou[0, 0] == pytest.approx(1, abs=1e-6)
    assert iou[0, 1] == pytest.approx(0, abs=1e-6)  # touching along a side
    assert iou[0, 2] == pytest.approx(50 / 150, abs=1e-6)  # half overlap
    assert iou[0, 3] == pytest.approx(1, abs=1e-6)  # the same square turned by 90 degrees
    octagon = 200 * (np.sqrt(2) - 1)  # square and its 45-degree turn intersect in a regular octagon
    assert iou[0, 4] == pytest.approx(octagon / (200 - octagon), abs=1e-6)
    assert (iou[5] == 0).all()  # zero-width box
    np.testing.assert_allclose(
        np_poly.polygon_iou(boxes, boxes[[2, 2, 0, 0, 0, 0]]), iou[np.arange(6), [2, 2, 0, 0, 0, 0]], atol=1e-7
    )


def test_direct_nms_functions_match_torch():
    rng = np.random.default_rng(13)
    xy = rng.uniform(0, 200, (400, 2)).astype(np.float32)
    boxes = np.concatenate((xy, xy + rng.uniform(5, 60, (400, 2)).astype(np.float32)), 1)
    scores = rng.uniform(0, 1, 400).astype(np.float32)
    idxs = rng.integers(0, 3, 400)
    tb, ts, ti = torch.from_numpy(boxes), torch.from_numpy(scores), torch.from_numpy(idxs)
    np.testing.assert_array_equal(np_nms.nms(boxes, scores, 0.5), ops.nms(tb, ts, 0.5).numpy())
    np.testing.assert_array_equal(
        np_nms.batched_nms(boxes, scores, idxs, 0.5), ops.batched_nms(tb, ts, ti, 0.5).numpy()
    )
    rb = np.concatenate((xy, rng.uniform(5, 60, (400, 2)), rng.uniform(0, 3, (400, 1))), 1).astype(np.float32)
    trb = torch.from_numpy(rb)
    for measure in ("probiou", "polygon"):
        np.testing.assert_array_equal(
            np_nms.rotated_nms(rb, scores, 0.3, measure, idxs), ops.rotated_nms(trb, ts, 0.3, measure, ti).numpy()
        )


def test_greedy_result_does_not_depend_on_chunk():
    rng = np.random.default_rng(14)
    xy = rng.uniform(0, 100, (700, 2)).astype(np.float32)
    boxes = np.concatenate((xy, xy + rng.uniform(5, 30, (700, 2)).astype(np.float32)), 1)
    scores = rng.uniform(0, 1, 700).astype(np.float32)
    ref = np_nms.greedy_nms(boxes, scores, 0.4, chunk=10_000)
    for chunk in (1, 7, 64, 699):
        np.testing.assert_array_equal(np_nms.greedy_nms(boxes, scores, 0.4, chunk=chunk), ref)
    np.testing.assert_array_equal(np_nms.greedy_nms(boxes, scores, 0.4, max_keep=5, chunk=3), ref[:5])


def test_bad_inputs_raise_the_runtime_error():
    with pytest.raises(RuntimeInputError, match="finite"):
        np_nms.nms(np.array([[0, 0, np.nan, 1]], np.float32), np.ones(1, np.float32), 0.5)
    with pytest.raises(RuntimeInputError, match=r"\(N, 4\)"):
        np_nms.nms(np.zeros((3, 5), np.float32), np.zeros(3, np.float32), 0.5)
    with pytest.raises(RuntimeInputError, match="iou must be one of"):
        np_nms.rotated_nms(np.zeros((1, 5), np.float32), np.zeros(1, np.float32), 0.5, iou="gauss")
    with pytest.raises(RuntimeInputError, match=r"\(B, C, A\)"):
        np_nms.non_max_suppression(np.zeros((6, 10), np.float32))
    with pytest.raises(RuntimeInputError, match=r"\[0, 1\]"):
        np_nms.non_max_suppression(np.zeros((1, 6, 10), np.float32), conf_thres=2)
