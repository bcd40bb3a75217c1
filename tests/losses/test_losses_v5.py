"""YOLOv5 anchor-based loss: matching on hand-built cases, perfect predictions, objectness by hand."""

import math
import types

import pytest
import torch
import torch.nn.functional as F

from uadlib.losses import AnchorLoss, v5_scaled_gains

# grid-unit anchors per level: only level 0's first two fit a 2.5 x 2 target (ratio < 4)
ANCHORS = torch.tensor(
    [
        [[1.0, 1.0], [2.0, 2.0], [8.0, 8.0]],
        [[10.0, 10.0], [12.0, 12.0], [14.0, 14.0]],
        [[20.0, 20.0], [24.0, 24.0], [30.0, 30.0]],
    ]
)


def _model(nc=3):
    head = types.SimpleNamespace(nc=nc, na=3, nl=3, stride=torch.tensor([8.0, 16.0, 32.0]), anchors=ANCHORS)
    return types.SimpleNamespace(head=head)


def _batch(xywh, cls=1.0):
    return {"batch_idx": torch.zeros(1), "cls": torch.tensor([[cls]]), "bboxes": torch.tensor([xywh])}


# centre (2.4, 4.8), size (2.5, 2.0) in the 8 x 8 grid of level 0
TARGET = [2.4 / 8, 4.8 / 8, 2.5 / 8, 2.0 / 8]


def test_match_single_target():
    loss = AnchorLoss(_model())
    t = torch.tensor([[0.0, 1.0, *TARGET]])
    valid, cell, tbox = loss.match(t, ANCHORS[0], (8, 8))
    # own cell (2, 4); x % 1 = 0.4 < 0.5 -> left cell (1, 4); (8 - 4.8) % 1 = 0.2 -> lower cell (2, 5)
    matched = {(k, a) for k, a, _ in valid.nonzero().tolist()}
    assert matched == {(k, a) for k in (0, 1, 4) for a in (0, 1)}  # anchor 2 (8x8) has ratio 4: no
    cells = {k: tuple(cell[k, 0, 0].tolist()) for k in (0, 1, 4)}
    assert cells == {0: (2, 4), 1: (1, 4), 4: (2, 5)}
    assert torch.allclose(tbox[0, 0, 0], torch.tensor([0.4, 0.8, 2.5, 2.0]), atol=1e-5)
    assert torch.allclose(tbox[1, 0, 0], torch.tensor([1.4, 0.8, 2.5, 2.0]), atol=1e-5)
    assert torch.allclose(tbox[4, 0, 0], torch.tensor([0.4, -0.2, 2.5, 2.0]), atol=1e-5)


def test_match_border_has_no_outer_neighbour():
    loss = AnchorLoss(_model())
    t = torch.tensor([[0.0, 0.0, 0.4 / 8, 7.7 / 8, 2.0 / 8, 2.0 / 8]])  # x within the first cell
    valid, cell, _ = loss.match(t, ANCHORS[0], (8, 8))
    ks = sorted({k for k, _, _ in valid.nonzero().tolist()})
    # left: x = 0.4 is not > 1; right: (8 - 0.4) % 1 = 0.6 >= 0.5; upper: 7.7 % 1 = 0.7 >= 0.5;
    # lower: 8 - 7.7 = 0.3 is not > 1 (the border) -> only the own cell
    assert ks == [0]
    assert tuple(cell[0, 0, 0].tolist()) == (0, 7)


def _logit(p):
    return math.log(p / (1 - p))


def _perfect_maps(nc=3, obj_logit=2.0, cls=1):
    maps = [torch.zeros(1, 3, s, s, 5 + nc) for s in (8, 4, 2)]
    for m in maps:
        m[..., 4] = obj_logit
    for (gi, gj), (tx, ty) in {(2, 4): (0.4, 0.8), (1, 4): (1.4, 0.8), (2, 5): (0.4, -0.2)}.items():
        for a in (0, 1):
            aw, ah = ANCHORS[0, a].tolist()
            m = maps[0][0, a, gj, gi]
            m[0], m[1] = _logit((tx + 0.5) / 2), _logit((ty + 0.5) / 2)
            m[2], m[3] = _logit(math.sqrt(2.5 / aw) / 2), _logit(math.sqrt(2.0 / ah) / 2)
            m[5:] = -20.0
            m[5 + cls] = 20.0
    return [m.requires_grad_(True) for m in maps]


def test_perfect_predictions():
    loss = AnchorLoss(_model())
    maps = _perfect_maps()
    total, items = loss(maps, _batch(TARGET))
    box, obj, cls = items.tolist()
    assert box < 1e-5 and cls < 1e-6
    # objectness by hand: BCE(2, t) = softplus(2) - 2 t, targets IoU = 1 at the 6 matched cells of P3
    sp = F.softplus(torch.tensor(2.0)).item()
    expected = 4.0 * (sp - 2 * 6 / (3 * 64)) + 1.0 * sp + 0.4 * sp
    assert obj == pytest.approx(expected, rel=1e-5)
    total.sum().backward()
    assert all(torch.isfinite(m.grad).all() for m in maps)
    assert torch.allclose(total.detach(), items)  # batch size 1


def test_imperfect_box_and_gains():
    maps = _perfect_maps()
    with torch.no_grad():
        maps[0][0, 0, 4, 2, 0] += 1.0  # move one matched prediction
    _, items = AnchorLoss(_model())(maps, _batch(TARGET))
    _, items2 = AnchorLoss(_model(), box=0.1, obj=2.0, cls=0.0)(maps, _batch(TARGET))
    assert items[0] > 1e-3
    assert torch.allclose(items2, items * torch.tensor([2.0, 2.0, 0.0]))


def test_no_targets():
    g = torch.Generator().manual_seed(0)
    maps = [torch.randn(2, 3, s, s, 8, generator=g).requires_grad_(True) for s in (8, 4, 2)]
    empty = {"batch_idx": torch.zeros(0), "cls": torch.zeros(0, 1), "bboxes": torch.zeros(0, 4)}
    total, items = AnchorLoss(_model())(maps, empty)
    expected = sum(b * F.softplus(m[..., 4]).mean() for b, m in zip((4.0, 1.0, 0.4), maps))
    assert items[0] == 0 and items[2] == 0
    assert items[1].item() == pytest.approx(expected.item(), rel=1e-5)
    total.sum().backward()


def test_single_class_has_no_class_term():
    maps = _perfect_maps(nc=1, cls=0)
    _, items = AnchorLoss(_model(nc=1))(maps, _batch(TARGET, cls=0.0))
    assert items[2] == 0


def test_efficiciou_selectable():
    maps = _perfect_maps()
    with torch.no_grad():
        maps[0][0, 1, 4, 2, 2] += 0.5  # wrong width at one match
    _, c = AnchorLoss(_model())(maps, _batch(TARGET))
    _, e = AnchorLoss(_model(), iou_type="efficiciou")(maps, _batch(TARGET))
    assert e[0] > c[0] > 0  # EfficiCIoU adds the width error on top of CIoU


def test_scaled_gains():
    assert v5_scaled_gains(3, 80, 640) == pytest.approx({"box": 0.05, "obj": 1.0, "cls": 0.5})
    g = v5_scaled_gains(4, 1, 320)
    assert g == pytest.approx({"box": 0.05 * 0.75, "obj": 0.25 * 0.75, "cls": 0.5 / 80 * 0.75})


def test_bad_inputs():
    with pytest.raises(TypeError, match="anchor_t"):
        AnchorLoss(_model(), anchor_th=3.0)
    with pytest.raises(ValueError, match="balance"):
        AnchorLoss(_model(), balance=(1.0, 1.0))
    with pytest.raises(ValueError, match="level 0"):
        AnchorLoss(_model())([torch.zeros(1, 3, 8, 8, 7)] * 3, _batch(TARGET))
