"""YOLOv8-OBB loss: rotated-frame DFL targets, angle re-parameterisation, empty / tiny boxes, the fixture."""

import math
import types

import pytest
import torch

from uadlib.core.boxes import xywh2xyxy
from uadlib.losses import OBBLoss, align_rbox_to_angle, rbox2dist
from uadlib.ops.anchors import bbox2dist, dist2rbox, make_anchors
from uadlib.ops.obb import probiou


def _model(nc=2):
    head = types.SimpleNamespace(nc=nc, reg_max=16, stride=torch.tensor([8.0, 16.0, 32.0]), no=64 + nc, ne=1)
    return types.SimpleNamespace(head=head)


def test_rbox2dist_inverts_dist2rbox():
    g = torch.Generator().manual_seed(0)
    points = torch.rand(50, 2, generator=g) * 10
    ltrb = torch.rand(50, 4, generator=g) * 6 + 0.1
    angle = (torch.rand(50, 1, generator=g) - 0.25) * math.pi
    box = torch.cat((dist2rbox(ltrb, angle, points), angle), -1)
    assert torch.allclose(rbox2dist(points, box, 15), ltrb, atol=1e-5)


def test_rbox2dist_axis_aligned_equals_bbox2dist():
    points = torch.tensor([[3.5, 4.5], [2.5, 2.5]])
    box = torch.tensor([[4.0, 4.0, 4.0, 3.0, 0.0], [3.0, 3.0, 2.0, 6.0, 0.0]])
    assert torch.allclose(rbox2dist(points, box, 15), bbox2dist(points, xywh2xyxy(box[:, :4]), 15))


def test_align_rbox_to_angle():
    t = torch.tensor([[1.0, 2.0, 4.0, 1.0, -1.2], [1.0, 2.0, 4.0, 1.0, 0.1], [0.0, 0.0, 3.0, 2.0, 1.5]])
    ref = torch.tensor([0.4, 0.0, -1.7])
    out = align_rbox_to_angle(t, ref)
    assert ((out[:, 4] - ref).abs() <= math.pi / 4 + 1e-6).all()
    # -1.2 + pi/2 = 0.37 with w and h swapped; 0.1 unchanged; 1.5 - pi = -1.64 (no swap)
    assert torch.allclose(out[0], torch.tensor([1.0, 2.0, 1.0, 4.0, -1.2 + math.pi / 2]))
    assert torch.allclose(out[1], t[1])
    assert torch.allclose(out[2], torch.tensor([0.0, 0.0, 3.0, 2.0, 1.5 - math.pi]))
    assert torch.allclose(probiou(out, t), probiou(t, t), atol=1e-5)  # the same boxes


def _maps(bs=2, nc=2, size=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(bs, 65 + nc, size // s, size // s, generator=g).requires_grad_(True) for s in (8, 16, 32)]


def test_empty_and_tiny_boxes():
    maps = _maps()
    loss = OBBLoss(_model())
    empty = {"batch_idx": torch.zeros(0), "cls": torch.zeros(0, 1), "bboxes": torch.zeros(0, 5)}
    total, items = loss(maps, empty)
    assert items[0] == 0 and items[2] == 0 and items[1] > 0
    total.sum().backward()
    tiny = {
        "batch_idx": torch.zeros(1),
        "cls": torch.zeros(1, 1),
        "bboxes": torch.tensor([[0.5, 0.5, 1.5 / 64, 0.3, 0.2]]),
    }  # 1.5 px wide: ignored
    assert torch.allclose(loss(maps, tiny)[1], items)


def test_perfect_prediction():
    # every anchor predicts the target box exactly: rotated-frame distances in two-bin distributions
    box_px = torch.tensor([32.0, 30.0, 28.0, 14.0, 0.5])
    shapes = [(8, 8), (4, 4), (2, 2)]
    points, stride = make_anchors(shapes, [8.0, 16.0, 32.0])
    grid_box = torch.cat((box_px[:4] / stride, box_px[4:].expand(len(points), 1)), -1)
    ltrb = rbox2dist(points, grid_box, 15)
    lo = ltrb.floor().long()
    frac = ltrb - lo
    logits = torch.full((len(points), 4, 16), -1e4)
    logits.scatter_(-1, lo[..., None], (1 - frac).clamp(min=1e-12).log()[..., None])
    logits.scatter_(-1, (lo + 1)[..., None], frac.clamp(min=1e-12).log()[..., None])
    cls = torch.tensor([[-12.0, 12.0]]).expand(len(points), 2)
    angle = torch.full((len(points), 1), 0.5)  # the head emits the angle in radians
    flat = torch.cat((logits.flatten(1), cls, angle), 1).T[None]
    maps, start = [], 0
    for h, w in shapes:
        maps.append(flat[..., start : start + h * w].reshape(1, -1, h, w).clone())
        start += h * w
    batch = {
        "batch_idx": torch.zeros(1),
        "cls": torch.tensor([[1.0]]),
        "bboxes": torch.cat((box_px[:4] / 64, box_px[4:]))[None],
    }
    for kind in ("probiou", "probiou+eiou"):
        _, items = OBBLoss(_model(), iou_type=kind)(maps, batch)
        assert items[0] < 7.5 * 1e-3  # 1 - ProbIoU of identical boxes is ~sqrt(2e-7)
        rotated = [m.clone() for m in maps]
        rotated[0][:, -1] += 1.0  # wrong angle at P3
        assert OBBLoss(_model(), iou_type=kind)(rotated, batch)[1][0] > 10 * items[0]


def test_angle_logit_input():
    maps = _maps(seed=4)
    batch = {
        "batch_idx": torch.tensor([0.0, 1.0]),
        "cls": torch.tensor([[1.0], [0.0]]),
        "bboxes": torch.tensor([[0.4, 0.4, 0.3, 0.5, 0.3], [0.6, 0.5, 0.5, 0.2, -0.4]]),
    }
    as_angle = [m.detach().clone() for m in maps]
    for m in as_angle:
        m[:, -1] = (m[:, -1].sigmoid() - 0.25) * math.pi
    a = OBBLoss(_model(), angle_is_logit=True)(maps, batch)[1]
    b = OBBLoss(_model())(as_angle, batch)[1]
    assert torch.allclose(a, b, rtol=1e-5)


def test_fixture_against_later_revision(monkeypatch, reference):
    # Informational fixture from a later reference revision (extra angle term, changed box term):
    # not a parity target. The class term (same assignment) agrees; the DFL term agrees exactly
    # once the angle re-parameterisation, which that revision does not do, is switched off.
    ref = reference("yolov8n-obb_nc2.pt")
    maps = [m.clone().requires_grad_(True) for m in ref["train_out"]]
    total, items = OBBLoss(_model(ref["nc"]))(maps, ref["targets"])
    assert torch.isfinite(total).all()
    assert items[1].item() == pytest.approx(ref["loss_items"][1].item(), rel=1e-5)
    assert torch.allclose(items, ref["loss_items"][:3], rtol=0.01)
    total.sum().backward()
    assert all(torch.isfinite(m.grad).all() for m in maps)
    import uadlib.losses.obb as obb_module

    monkeypatch.setattr(obb_module, "align_rbox_to_angle", lambda target, angle: target)
    _, plain = OBBLoss(_model(ref["nc"]))(ref["train_out"], ref["targets"])
    assert plain[2].item() == pytest.approx(ref["loss_items"][2].item(), rel=1e-5)


def test_bad_iou_type():
    with pytest.raises(ValueError, match="iou_type"):
        OBBLoss(_model(), iou_type="ciou")
