"""YOLOv8 detection loss: reference parity, DFL by hand, empty batches, perfect predictions, hyperparameters."""

import math
import types

import pytest
import torch
import torch.nn.functional as F

from uadlib.losses import DetectionLoss, dfl_decode
from uadlib.losses.dfl import distribution_focal_loss
from uadlib.ops.anchors import bbox2dist, make_anchors


def _model(nc=4, strides=(8.0, 16.0, 32.0)):
    head = types.SimpleNamespace(nc=nc, reg_max=16, stride=torch.tensor(strides), no=64 + nc)
    return types.SimpleNamespace(head=head)


def test_reference_parity(reference):
    ref = reference("yolov8n_nc4.pt")
    loss = DetectionLoss(_model(ref["nc"]))
    total, items = loss(ref["train_out"], ref["targets"])
    rel_items = ((items - ref["loss_items"]).abs() / ref["loss_items"].abs()).max()
    rel_sum = ((total.detach() - ref["loss_sum"]).abs() / ref["loss_sum"].abs()).max()
    assert rel_items <= 1e-4, (items, ref["loss_items"])
    assert rel_sum <= 1e-4, (total, ref["loss_sum"])
    assert list(loss.loss_names) == list(ref["loss_names"])


def test_dfl_by_hand():
    logits = torch.randn(3, 4 * 16)
    target = torch.tensor([[2.3, 0.0, 7.75, 14.5]] * 3)
    log_p = logits.view(3, 4, 16).log_softmax(-1)
    by_hand = []
    for side, t in enumerate([2.3, 0.0, 7.75, 14.5]):
        i = math.floor(t)
        by_hand.append(-((i + 1 - t) * log_p[:, side, i] + (t - i) * log_p[:, side, i + 1]))
    expected = torch.stack(by_hand, -1).mean(-1)
    assert torch.allclose(distribution_focal_loss(logits, target, 16), expected, atol=1e-6)


def test_dfl_decode_expectation():
    logits = torch.full((1, 64), -1e4)
    logits[0, 3], logits[0, 4] = 0.0, 0.0  # side l: half on bin 3, half on bin 4 -> 3.5
    logits[0, 16 + 10] = 0.0  # side t: bin 10
    logits[0, 32:48] = 0.0  # side r: uniform -> 7.5
    logits[0, 48] = 0.0  # side b: bin 0
    assert torch.allclose(dfl_decode(logits, 16), torch.tensor([[3.5, 10.0, 7.5, 0.0]]))


def _maps(bs=2, nc=4, size=64, strides=(8, 16, 32), seed=0):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(bs, 64 + nc, size // s, size // s, generator=g).requires_grad_(True) for s in strides]


def test_empty_batch_is_class_term_only():
    maps = _maps()
    empty = {"batch_idx": torch.zeros(0), "cls": torch.zeros(0, 1), "bboxes": torch.zeros(0, 4)}
    total, items = DetectionLoss(_model())(maps, empty)
    cls_logits = torch.cat([m[:, 64:].flatten() for m in maps])
    # BCE against all-zero targets is softplus(logit); normalised by max(score sum, 1) = 1
    assert items[1].item() == pytest.approx(0.5 * F.softplus(cls_logits).sum().item(), rel=1e-5)
    assert items[0] == 0 and items[2] == 0
    total.sum().backward()
    assert all(torch.isfinite(m.grad).all() for m in maps)


def test_image_without_boxes_and_backward():
    maps = _maps(bs=3)
    batch = {
        "batch_idx": torch.tensor([0.0, 0.0, 2.0]),
        "cls": torch.tensor([[1.0], [3.0], [0.0]]),
        "bboxes": torch.tensor([[0.3, 0.3, 0.3, 0.4], [0.7, 0.6, 0.4, 0.3], [0.5, 0.5, 0.6, 0.6]]),
    }
    total, items = DetectionLoss(_model())(maps, batch)
    assert torch.isfinite(total).all() and (items > 0).all()
    assert torch.allclose(total.detach(), items * 3)
    total.sum().backward()
    assert all(torch.isfinite(m.grad).all() for m in maps)


def test_box_order_within_image_is_irrelevant():
    maps = _maps(seed=3)
    boxes = torch.tensor([[0.3, 0.3, 0.3, 0.4], [0.7, 0.6, 0.4, 0.3], [0.5, 0.5, 0.6, 0.6]])
    a = {"batch_idx": torch.tensor([0.0, 1.0, 0.0]), "cls": torch.tensor([[1.0], [3.0], [2.0]]), "bboxes": boxes}
    perm = [2, 1, 0]
    b = {"batch_idx": a["batch_idx"][perm], "cls": a["cls"][perm], "bboxes": boxes[perm]}
    loss = DetectionLoss(_model())
    assert torch.allclose(loss(maps, a)[1], loss(maps, b)[1], rtol=1e-5)


def _perfect_maps(box_xyxy_px, nc, cls, size=64, strides=(8, 16, 32)):
    """Maps whose every anchor predicts exactly ``box`` (sharp two-bin distributions) and class ``cls``."""
    shapes = [(size // s, size // s) for s in strides]
    points, stride = make_anchors(shapes, strides)
    ltrb = bbox2dist(points, box_xyxy_px / stride, 15)  # grid units, clamped like the targets
    lo = ltrb.floor().long()
    frac = ltrb - lo
    logits = torch.full((points.shape[0], 4, 16), -1e4)
    logits.scatter_(-1, lo[..., None], (1 - frac).clamp(min=1e-12).log()[..., None])
    logits.scatter_(-1, (lo + 1)[..., None], frac.clamp(min=1e-12).log()[..., None])
    cls_logits = torch.full((points.shape[0], nc), -12.0)
    cls_logits[:, cls] = 12.0
    flat = torch.cat((logits.flatten(1), cls_logits), 1).T[None]  # (1, C, A)
    out, start = [], 0
    for h, w in shapes:
        out.append(flat[..., start : start + h * w].reshape(1, -1, h, w).clone())
        start += h * w
    return out


def test_perfect_prediction_has_near_zero_box_loss():
    box = torch.tensor([20.0, 16.0, 44.0, 40.0])  # pixels in a 64 px image
    maps = _perfect_maps(box, 4, 2)
    batch = {
        "batch_idx": torch.zeros(1),
        "cls": torch.tensor([[2.0]]),
        "bboxes": torch.tensor([[32.0, 28.0, 24.0, 24.0]]) / 64,
    }
    loss = DetectionLoss(_model())
    _, items = loss(maps, batch)
    assert items[0] < 1e-4  # 7.5 * (1 - CIoU) with CIoU = 1 up to eps
    shifted = [m.clone() for m in maps]
    shifted[0][:, :64] = shifted[0][:, :64].roll(1, dims=1)  # break the boxes of the P3 level
    assert loss(shifted, batch)[1][0] > 10 * items[0] + 1e-3


@pytest.mark.parametrize("kind", ["iou", "giou", "diou", "ciou", "eiou", "efficiciou"])
def test_iou_types_run(kind):
    maps = _maps()
    batch = {
        "batch_idx": torch.tensor([0.0, 1.0]),
        "cls": torch.tensor([[1.0], [0.0]]),
        "bboxes": torch.tensor([[0.4, 0.4, 0.3, 0.5], [0.6, 0.5, 0.5, 0.2]]),
    }
    total, items = DetectionLoss(_model(), iou_type=kind)(maps, batch)
    assert torch.isfinite(total).all() and items[0] > 0


def test_bad_hyperparameters_and_inputs():
    with pytest.raises(TypeError, match="did you mean 'topk'"):
        DetectionLoss(_model(), top_k=5)
    with pytest.raises(ValueError, match="iou_type"):
        DetectionLoss(_model(), iou_type="wiou")
    loss = DetectionLoss(_model())
    maps = _maps()
    with pytest.raises(ValueError, match="level 1"):
        loss([maps[0], maps[1][:, :10], maps[2]], {})
    with pytest.raises(KeyError, match="bboxes"):
        loss(maps, {"batch_idx": torch.zeros(1), "cls": torch.zeros(1, 1)})
    with pytest.raises(ValueError, match="batch_idx"):
        loss(maps, {"batch_idx": torch.tensor([5.0]), "cls": torch.zeros(1, 1), "bboxes": torch.rand(1, 4)})
    with pytest.raises(ValueError, match="class ids"):
        loss(maps, {"batch_idx": torch.zeros(1), "cls": torch.full((1, 1), 4.0), "bboxes": torch.rand(1, 4)})
