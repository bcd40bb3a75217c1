"""IoU family: hand-computed values, gradients (gradcheck), degenerate boxes."""

import math

import pytest
import torch

from uadlib.losses import bbox_iou_loss
from uadlib.losses.iou import IOU_KINDS
from uadlib.ops.iou import aligned_iou


def _hand_values():
    # box1 = (0, 0, 4, 2): w 4, h 2, centre (2, 1); box2 = (1, 0, 3, 3): w 2, h 3, centre (2, 1.5)
    inter, union = 2 * 2, 8 + 6 - 4
    iou = inter / union  # 0.4
    cw, ch = 4.0, 3.0  # enclosing box (0, 0, 4, 3)
    rho2, c2 = 0.5**2, cw**2 + ch**2
    v = 4 / math.pi**2 * (math.atan(2 / 3) - math.atan(4 / 2)) ** 2
    alpha = v / (1 - iou + v)
    size = (4 - 2) ** 2 / cw**2 + (2 - 3) ** 2 / ch**2
    return {
        "iou": iou,
        "giou": iou - (cw * ch - union) / (cw * ch),
        "diou": iou - rho2 / c2,
        "ciou": iou - rho2 / c2 - alpha * v,
        "eiou": iou - rho2 / c2 - size,
        "efficiciou": iou - rho2 / c2 - alpha * v - size,
    }


@pytest.mark.parametrize("kind", IOU_KINDS)
def test_hand_computed(kind):
    b1 = torch.tensor([0.0, 0.0, 4.0, 2.0], dtype=torch.float64)
    b2 = torch.tensor([1.0, 0.0, 3.0, 3.0], dtype=torch.float64)
    expected = _hand_values()[kind]
    assert aligned_iou(b1, b2, kind).item() == pytest.approx(expected, abs=1e-6)
    assert bbox_iou_loss(b1, b2, kind).item() == pytest.approx(1 - expected, abs=1e-6)
    # centre-size input gives the same value; the measures are symmetric in their arguments
    x1 = torch.tensor([2.0, 1.0, 4.0, 2.0], dtype=torch.float64)
    x2 = torch.tensor([2.0, 1.5, 2.0, 3.0], dtype=torch.float64)
    assert aligned_iou(x1, x2, kind, xywh=True).item() == pytest.approx(expected, abs=1e-6)
    assert aligned_iou(b2, b1, kind).item() == pytest.approx(expected, abs=1e-6)


def test_hand_computed_offset_squares():
    # (0,0,2,2) and (1,1,3,3): IoU 1/7, enclosing 3x3, centre distance^2 = 2, same aspect (v = 0)
    b1, b2 = torch.tensor([0.0, 0, 2, 2]), torch.tensor([1.0, 1, 3, 3])
    assert aligned_iou(b1, b2, "giou").item() == pytest.approx(1 / 7 - 2 / 9, abs=1e-6)
    for kind in ("diou", "ciou", "eiou", "efficiciou"):
        assert aligned_iou(b1, b2, kind).item() == pytest.approx(1 / 7 - 2 / 18, abs=1e-6)


def test_broadcast_and_bad_shape():
    b1 = torch.rand(5, 1, 2) * 4
    boxes1 = torch.cat((b1, b1 + 1 + torch.rand(5, 1, 2)), -1)  # (5, 1, 4)
    boxes2 = torch.cat((b1[:3, 0], b1[:3, 0] + 2), -1)[None]  # (1, 3, 4)
    assert aligned_iou(boxes1, boxes2, "ciou").shape == (5, 3)
    with pytest.raises(ValueError, match="must be"):
        aligned_iou(torch.rand(3, 5), torch.rand(3, 5))
    with pytest.raises(ValueError, match="unknown kind"):
        aligned_iou(boxes1, boxes1, "wiou")


def _generic_pairs(n=6):
    # Overlapping, non-degenerate, no ties between coordinates (max/min are differentiable there).
    g = torch.Generator().manual_seed(0)
    xy1 = torch.rand(n, 2, generator=g, dtype=torch.float64) * 2
    wh1 = torch.rand(n, 2, generator=g, dtype=torch.float64) * 2 + 1
    xy2 = xy1 + torch.rand(n, 2, generator=g, dtype=torch.float64) * 0.6 + 0.1
    wh2 = torch.rand(n, 2, generator=g, dtype=torch.float64) * 2 + 1
    return torch.cat((xy1, xy1 + wh1), -1), torch.cat((xy2, xy2 + wh2), -1)


@pytest.mark.parametrize("kind", IOU_KINDS)
def test_gradcheck(kind):
    b1, b2 = _generic_pairs()
    b1.requires_grad_(True)
    b2.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda p, t: aligned_iou(p, t, kind, detach_alpha=False), (b1, b2))


def test_detached_alpha_gradient_matches_formula():
    # CIoU with alpha held constant, written out independently on scalars.
    b1, b2 = _generic_pairs(1)
    p = b1[0].clone().requires_grad_(True)
    t = b2[0]
    aligned_iou(p, t, "ciou").backward()
    q = b1[0].clone().requires_grad_(True)
    w1, h1, w2, h2 = q[2] - q[0], q[3] - q[1], t[2] - t[0], t[3] - t[1]
    iw = torch.minimum(q[2], t[2]) - torch.maximum(q[0], t[0])
    ih = torch.minimum(q[3], t[3]) - torch.maximum(q[1], t[1])
    inter = iw * ih
    iou = inter / (w1 * h1 + w2 * h2 - inter)
    cw = torch.maximum(q[2], t[2]) - torch.minimum(q[0], t[0])
    ch = torch.maximum(q[3], t[3]) - torch.minimum(q[1], t[1])
    rho2 = ((q[0] + q[2] - t[0] - t[2]) / 2) ** 2 + ((q[1] + q[3] - t[1] - t[3]) / 2) ** 2
    v = 4 / math.pi**2 * (torch.atan(w2 / h2) - torch.atan(w1 / h1)) ** 2
    alpha = (v / (1 - iou + v)).detach()
    (iou - rho2 / (cw**2 + ch**2) - alpha * v).backward()
    assert torch.allclose(p.grad, q.grad, atol=1e-6)


DEGENERATE = {
    "zero_width": ([1.0, 1.0, 1.0, 3.0], [0.0, 0.0, 2.0, 2.0]),
    "both_zero_width": ([1.0, 1.0, 1.0, 3.0], [1.0, 0.0, 1.0, 2.0]),
    "identical": ([0.0, 0.0, 2.0, 2.0], [0.0, 0.0, 2.0, 2.0]),
    "far_apart": ([0.0, 0.0, 1.0, 1.0], [1e4, 1e4, 1e4 + 1, 1e4 + 1]),
    "zero_area_enclosing": ([1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]),
    "inverted": ([2.0, 2.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0]),
    "all_zero": ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]),
}


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("case", sorted(DEGENERATE))
@pytest.mark.parametrize("kind", IOU_KINDS)
def test_degenerate_finite(kind, case, dtype):
    p = torch.tensor(DEGENERATE[case][0], dtype=dtype, requires_grad=True)
    t = torch.tensor(DEGENERATE[case][1], dtype=dtype, requires_grad=True)
    loss = bbox_iou_loss(p, t, kind)
    loss.backward()
    assert torch.isfinite(loss)
    assert torch.isfinite(p.grad).all() and torch.isfinite(t.grad).all()


@pytest.mark.parametrize("kind", IOU_KINDS)
def test_degenerate_values(kind):
    same = bbox_iou_loss(torch.tensor([0.0, 0, 2, 2]), torch.tensor([0.0, 0, 2, 2]), kind)
    assert same.item() == pytest.approx(0.0, abs=1e-6)
    far = aligned_iou(torch.tensor([0.0, 0, 1, 1]), torch.tensor([1e4, 1e4, 1e4 + 1, 1e4 + 1]), "iou")
    assert far.item() == 0.0
    if kind == "giou":  # far apart: the enclosing box is almost all empty space
        far_g = aligned_iou(torch.tensor([0.0, 0, 1, 1]), torch.tensor([1e4, 1e4, 1e4 + 1, 1e4 + 1]), "giou")
        assert far_g.item() == pytest.approx(-1.0, abs=1e-6)
