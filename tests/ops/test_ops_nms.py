"""Greedy NMS equals a naive per-box loop; post-processing of head outputs."""

import math

import pytest
import torch

from uadlib.core.boxes import xywh2xyxy
from uadlib.ops.boxes import box_iou
from uadlib.ops.nms import (
    batched_nms,
    greedy_suppression,
    nms,
    non_max_suppression,
    non_max_suppression_obb,
    rotated_nms,
)
from uadlib.ops.obb import pairwise_probiou
from uadlib.ops.polygon import pairwise_polygon_iou


def naive_greedy(boxes, scores, thres, groups=None, iou=box_iou):
    """Textbook greedy NMS, one box at a time (stable order for equal scores)."""
    order = sorted(range(len(scores)), key=lambda i: -float(scores[i]))  # sorted() is stable
    ious = iou(boxes, boxes).tolist()  # ious[i][j]: box i (the higher-ranked one) against box j
    groups = groups.tolist() if groups is not None else None
    suppressed = [False] * len(order)
    keep = []
    for a, i in enumerate(order):
        if suppressed[a]:
            continue
        keep.append(i)
        for b in range(a + 1, len(order)):
            j = order[b]
            if groups is not None and groups[i] != groups[j]:
                continue
            if ious[i][j] > thres:
                suppressed[b] = True
    return keep


def random_case(seed, n_max=250, width=4):
    g = torch.Generator().manual_seed(seed)
    n = int(torch.randint(1, n_max, (1,), generator=g))
    xy = torch.rand(n, 2, generator=g) * 100
    wh = torch.rand(n, 2, generator=g) * 40 + 1
    if width == 4:
        boxes = torch.cat((xy, xy + wh), 1)
    else:
        boxes = torch.cat((xy, wh, (torch.rand(n, 1, generator=g) - 0.5) * math.pi), 1)
    # coarse scores give many exact ties; some exact duplicate boxes
    scores = torch.randint(0, 6, (n,), generator=g).float() / 5
    dup = torch.randint(0, n, (n // 5,), generator=g)
    if dup.numel():
        boxes[n - dup.numel() :] = boxes[dup]
    groups = torch.randint(0, 3, (n,), generator=g)
    return boxes, scores, groups


@pytest.mark.parametrize("seed", range(30))
def test_nms_equals_naive_loop(seed):
    boxes, scores, groups = random_case(seed)
    thres = [0.3, 0.5, 0.7][seed % 3]
    assert nms(boxes, scores, thres).tolist() == naive_greedy(boxes, scores, thres)
    assert batched_nms(boxes, scores, groups, thres).tolist() == naive_greedy(boxes, scores, thres, groups)


@pytest.mark.parametrize("chunk", [1, 3, 16, 1000])
def test_chunk_size_does_not_change_result(chunk):
    boxes, scores, groups = random_case(123, n_max=400)
    ref = naive_greedy(boxes, scores, 0.45, groups)
    assert greedy_suppression(boxes, scores, 0.45, groups=groups, chunk=chunk).tolist() == ref


def test_long_overlap_chain():
    # each box overlaps only its neighbours, scores decreasing along the chain: the keep pattern
    # alternates, the worst case for the fixed-point resolution inside a chunk
    x = torch.arange(60, dtype=torch.float32) * 0.6
    boxes = torch.stack((x, torch.zeros_like(x), x + 1, torch.ones_like(x)), 1)
    scores = torch.linspace(1, 0.1, 60)
    assert nms(boxes, scores, 0.2).tolist() == naive_greedy(boxes, scores, 0.2) == list(range(0, 60, 2))


def test_ties_keep_lower_index_and_duplicates():
    boxes = torch.tensor([[0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10], [50, 50, 60, 60.0]])
    scores = torch.tensor([0.5, 0.9, 0.9, 0.9])
    assert nms(boxes, scores, 0.5).tolist() == [1, 3]


def test_max_keep_is_a_prefix():
    boxes, scores, _ = random_case(5, n_max=600)
    full = nms(boxes, scores, 0.5)
    assert greedy_suppression(boxes, scores, 0.5, max_keep=7, chunk=4).tolist() == full[:7].tolist()


def test_empty_and_bad_input():
    assert nms(torch.zeros(0, 4), torch.zeros(0), 0.5).shape == (0,)
    assert nms(torch.zeros(0, 4), torch.zeros(0), 0.5).dtype == torch.long
    with pytest.raises(ValueError, match=r"\(N, 4\)"):
        nms(torch.zeros(3, 5), torch.zeros(3), 0.5)
    with pytest.raises(ValueError, match="scores"):
        nms(torch.zeros(3, 4), torch.zeros(2), 0.5)
    with pytest.raises(ValueError, match="finite"):
        nms(torch.zeros(1, 4), torch.tensor([float("nan")]), 0.5)
    with pytest.raises(ValueError, match="iou must be"):
        rotated_nms(torch.zeros(1, 5), torch.zeros(1), 0.5, iou="giou")


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("kind", ["probiou", "polygon"])
def test_rotated_nms_equals_naive_loop(seed, kind):
    boxes, scores, groups = random_case(seed, n_max=120, width=5)
    iou = pairwise_probiou if kind == "probiou" else pairwise_polygon_iou
    assert rotated_nms(boxes, scores, 0.4, iou=kind).tolist() == naive_greedy(boxes, scores, 0.4, iou=iou)
    got = rotated_nms(boxes, scores, 0.4, iou=kind, idxs=groups).tolist()
    assert got == naive_greedy(boxes, scores, 0.4, groups, iou=iou)


def _head_output(boxes_xywh, class_scores, angle=None):
    """(1, 4 + nc [+ 1], A) from (A, 4) boxes and (A, nc) scores."""
    parts = [boxes_xywh.T, class_scores.T] + ([angle[None]] if angle is not None else [])
    return torch.cat(parts, 0)[None]


def test_non_max_suppression_single_and_multi_label():
    xywh = torch.tensor([[50, 50, 20, 20], [51, 50, 20, 20], [150, 150, 30, 30], [10, 10, 4, 4.0]])
    cls = torch.tensor([[0.9, 0.1], [0.8, 0.6], [0.2, 0.7], [0.1, 0.2]])
    (out,) = non_max_suppression(_head_output(xywh, cls), conf_thres=0.25, iou_thres=0.5)
    # anchor 1 (best class 0) is suppressed by anchor 0; anchor 3 is below the threshold
    assert out.shape == (2, 6)
    assert torch.allclose(out[:, :4], xywh2xyxy(xywh[[0, 2]]))
    assert out[:, 4].tolist() == pytest.approx([0.9, 0.7]) and out[:, 5].tolist() == [0, 1]
    (multi,) = non_max_suppression(_head_output(xywh, cls), conf_thres=0.25, iou_thres=0.5, multi_label=True)
    # class 1 of anchor 1 (0.6) survives: class-aware NMS, nothing of class 1 overlaps it
    assert multi[:, 4].tolist() == pytest.approx([0.9, 0.7, 0.6]) and multi[:, 5].tolist() == [0, 1, 1]
    (agn,) = non_max_suppression(_head_output(xywh, cls), 0.25, 0.5, multi_label=True, agnostic=True)
    assert agn[:, 4].tolist() == pytest.approx([0.9, 0.7])
    (only1,) = non_max_suppression(_head_output(xywh, cls), 0.25, 0.5, classes=[1])
    assert only1[:, 5].tolist() == [1]


def test_non_max_suppression_matches_naive_on_random_heads():
    g = torch.Generator().manual_seed(0)
    pred = torch.cat(
        (
            torch.rand(2, 2, 500, generator=g) * 300,
            torch.rand(2, 2, 500, generator=g) * 60 + 5,
            torch.rand(2, 3, 500, generator=g),
        ),
        1,
    )
    outs = non_max_suppression(pred, conf_thres=0.3, iou_thres=0.6, max_det=40)
    for b, out in enumerate(outs):
        x = pred[b].T
        conf, cls = x[:, 4:].max(1)
        sel = conf > 0.3
        boxes = xywh2xyxy(x[sel, :4])
        keep = naive_greedy(boxes, conf[sel], 0.6, cls[sel])[:40]
        assert out.shape == (40, 6)
        assert torch.equal(out[:, :4], boxes[keep]) and torch.equal(out[:, 5], cls[sel][keep].float())


def test_max_det_max_nms_and_empty():
    xywh = torch.rand(300, 4) * 10 + torch.tensor([0, 0, 1, 1.0])
    xywh[:, 0] = torch.arange(300) * 20.0  # disjoint boxes
    scores = torch.rand(300, 1) * 0.5 + 0.4
    (out,) = non_max_suppression(_head_output(xywh, scores), 0.25, 0.7, max_det=10)
    assert out.shape == (10, 6)
    assert torch.equal(out[:, 4], scores[:, 0].sort(descending=True).values[:10])
    (few,) = non_max_suppression(_head_output(xywh, scores), 0.25, 0.7, max_nms=5)
    assert few.shape == (5, 6)
    (none,) = non_max_suppression(_head_output(xywh, scores * 0), 0.25, 0.7)
    assert none.shape == (0, 6)
    with pytest.raises(ValueError, match="channels"):
        non_max_suppression(torch.zeros(1, 4, 10))


def test_non_max_suppression_obb():
    xywh = torch.tensor([[50, 50, 40, 10], [50, 50, 40, 10], [150, 150, 30, 30.0]])
    cls = torch.tensor([[0.9], [0.8], [0.7]])
    angle = torch.tensor([0.3, 0.3 + math.pi / 2, 1.0])  # box 1 is box 0 turned by 90 degrees
    for kind in ("probiou", "polygon"):
        (out,) = non_max_suppression_obb(_head_output(xywh, cls, angle), 0.25, 0.5, iou=kind)
        assert out.shape == (3, 7)  # the crossed boxes overlap with IoU 1/7 < 0.5
        assert torch.allclose(out[:, 4], angle) and out[:, 5].tolist() == pytest.approx([0.9, 0.8, 0.7])
        (out,) = non_max_suppression_obb(_head_output(xywh, cls, angle), 0.25, 0.1, iou=kind)
        assert out[:, 5].tolist() == pytest.approx([0.9, 0.7])


@pytest.mark.gpu
def test_cuda_matches_cpu():
    boxes, scores, groups = random_case(11, n_max=400)
    dev = torch.device("cuda")
    assert torch.equal(nms(boxes.to(dev), scores.to(dev), 0.5).cpu(), nms(boxes, scores, 0.5))
    got = batched_nms(boxes.to(dev), scores.to(dev), groups.to(dev), 0.5).cpu()
    assert torch.equal(got, batched_nms(boxes, scores, groups, 0.5))
    rboxes, rscores, _ = random_case(12, n_max=200, width=5)
    for kind in ("probiou", "polygon"):
        got = rotated_nms(rboxes.to(dev), rscores.to(dev), 0.4, iou=kind).cpu()
        assert torch.equal(got, rotated_nms(rboxes, rscores, 0.4, iou=kind))
    assert torch.allclose(
        pairwise_polygon_iou(rboxes.to(dev), rboxes.to(dev)).cpu(), pairwise_polygon_iou(rboxes, rboxes), atol=1e-5
    )
