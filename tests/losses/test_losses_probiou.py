"""ProbIoU (paper 004 Eqs. 4-5) and its CIoU / EIoU variants: hand values, gradients, degenerate boxes."""

import math

import numpy as np
import pytest
import torch

from uadlib.losses import rotated_eiou_penalty, rotated_iou, rotated_iou_loss
from uadlib.losses.iou import ROTATED_IOU_KINDS
from uadlib.ops.iou import aligned_iou


def _naive_probiou(b1, b2):
    """Bhattacharyya distance of the two boxes' Gaussians from full 2x2 matrices, then 1 - Hellinger."""

    def cov(b):
        r = np.array([[math.cos(b[4]), -math.sin(b[4])], [math.sin(b[4]), math.cos(b[4])]])
        return r @ np.diag([b[2] ** 2 / 12, b[3] ** 2 / 12]) @ r.T

    s1, s2 = cov(b1), cov(b2)
    s = (s1 + s2) / 2
    d = np.array(b1[:2]) - np.array(b2[:2])
    shape = np.linalg.det(s) / math.sqrt(np.linalg.det(s1) * np.linalg.det(s2))
    bd = d @ np.linalg.inv(s) @ d / 8 + 0.5 * math.log(shape)
    return 1 - math.sqrt(1 - math.exp(-bd))


def test_hand_computed_shift():
    # two 2x2 squares one unit apart: Sigma = diag(1/3, 1/3), D_B = 1/8 * 1 * 3 = 3/8, shape term 0
    b1 = torch.tensor([0.0, 0.0, 2.0, 2.0, 0.0], dtype=torch.float64)
    b2 = torch.tensor([1.0, 0.0, 2.0, 2.0, 0.0], dtype=torch.float64)
    expected = 1 - math.sqrt(1 - math.exp(-0.375))
    assert rotated_iou(b1, b2).item() == pytest.approx(expected, abs=1e-6)


def test_hand_computed_shape_only():
    # same centre, 2x2 vs 4x1: Sigma1 = diag(1/3, 1/3), Sigma2 = diag(4/3, 1/12)
    # D_B = 1/2 ln(det((S1+S2)/2) / sqrt(det S1 det S2)) = 1/2 ln((5/6 * 5/24) / sqrt(1/9 * 1/9))
    b1 = torch.tensor([3.0, 3.0, 2.0, 2.0, 0.0], dtype=torch.float64)
    b2 = torch.tensor([3.0, 3.0, 4.0, 1.0, 0.0], dtype=torch.float64)
    bd = 0.5 * math.log((5 / 6 * 5 / 24) / (1 / 9))
    assert rotated_iou(b1, b2).item() == pytest.approx(1 - math.sqrt(1 - math.exp(-bd)), abs=1e-6)


def test_matches_naive_on_random_rotated_boxes():
    g = torch.Generator().manual_seed(1)
    n = 20
    xy = torch.rand(n, 2, 2, generator=g, dtype=torch.float64) * 4
    wh = torch.rand(n, 2, 2, generator=g, dtype=torch.float64) * 3 + 0.5
    r = (torch.rand(n, 2, 1, generator=g, dtype=torch.float64) - 0.5) * 2 * math.pi
    boxes = torch.cat((xy, wh, r), -1)
    ours = rotated_iou(boxes[:, 0], boxes[:, 1])
    naive = torch.tensor([_naive_probiou(b[0].tolist(), b[1].tolist()) for b in boxes], dtype=torch.float64)
    # the reference clamps D_B to [1e-7, 100] and adds eps inside the sqrt: tiny offsets only
    assert torch.allclose(ours, naive, atol=1e-3)
    assert (ours - naive).abs().median() < 1e-5


def test_equivalent_parameterisations():
    b = torch.tensor([[2.0, 1.0, 3.0, 1.0, 0.3]], dtype=torch.float64)
    other = torch.tensor([[2.5, 1.2, 2.0, 1.5, -0.2]], dtype=torch.float64)
    swapped = torch.tensor([[2.0, 1.0, 1.0, 3.0, 0.3 + math.pi / 2]], dtype=torch.float64)
    flipped = torch.tensor([[2.0, 1.0, 3.0, 1.0, 0.3 + math.pi]], dtype=torch.float64)
    base = rotated_iou(b, other)
    assert torch.allclose(rotated_iou(swapped, other), base)
    assert torch.allclose(rotated_iou(flipped, other), base)


def test_eiou_penalty_axis_aligned_equals_eiou():
    # theta = 0: the penalty is exactly EIoU's rho^2/c^2 + dw^2/C_w^2 + dh^2/C_h^2
    p = torch.tensor([2.0, 1.0, 4.0, 2.0, 0.0], dtype=torch.float64)  # xyxy (0, 0, 4, 2)
    t = torch.tensor([2.0, 1.5, 2.0, 3.0, 0.0], dtype=torch.float64)  # xyxy (1, 0, 3, 3)
    expected = 0.25 / 25 + 4 / 16 + 1 / 9
    assert rotated_eiou_penalty(p, t).item() == pytest.approx(expected, abs=1e-6)
    penalty = aligned_iou(p[:4], t[:4], "iou", xywh=True) - aligned_iou(p[:4], t[:4], "eiou", xywh=True)
    assert rotated_eiou_penalty(p, t).item() == pytest.approx(penalty.item(), abs=1e-6)
    sim = rotated_iou(p, t, "probiou+eiou")
    assert sim.item() == pytest.approx(rotated_iou(p, t).item() - expected, abs=1e-6)


def test_eiou_penalty_rotation_invariant():
    # rotating the whole scene about the origin leaves the target-frame enclosure unchanged
    p = torch.tensor([2.0, 1.0, 4.0, 2.0, 0.2], dtype=torch.float64)
    t = torch.tensor([2.5, 1.5, 2.0, 3.0, -0.1], dtype=torch.float64)
    phi = 0.7
    rot = torch.tensor([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]], dtype=torch.float64)

    def turn(b):
        return torch.cat((rot @ b[:2], b[2:4], b[4:] + phi))

    assert rotated_eiou_penalty(turn(p), turn(t)).item() == pytest.approx(rotated_eiou_penalty(p, t).item())
    assert rotated_iou(turn(p), turn(t), "probiou+eiou").item() == pytest.approx(
        rotated_iou(p, t, "probiou+eiou").item()
    )


def test_ciou_variant_hand():
    p = torch.tensor([2.0, 1.0, 4.0, 2.0, 0.1], dtype=torch.float64)
    t = torch.tensor([2.5, 1.5, 2.0, 3.0, 0.4], dtype=torch.float64)
    s = rotated_iou(p, t).item()
    v = 4 / math.pi**2 * (math.atan(2 / 3) - math.atan(4 / 2)) ** 2
    alpha = v / (v - s + 1)
    assert rotated_iou(p, t, "probiou+ciou").item() == pytest.approx(s - alpha * v, abs=1e-6)


@pytest.mark.parametrize("kind", ["probiou", "probiou+eiou"])
def test_gradcheck(kind):
    g = torch.Generator().manual_seed(2)
    p = torch.cat(
        (torch.rand(5, 2, generator=g) * 2, torch.rand(5, 2, generator=g) * 2 + 1, torch.rand(5, 1, generator=g)), -1
    ).double()
    t = (
        p
        + torch.cat(
            (
                torch.rand(5, 2, generator=g) * 0.5,
                torch.rand(5, 2, generator=g) * 0.5,
                torch.rand(5, 1, generator=g) * 0.5,
            ),
            -1,
        ).double()
    )
    p.requires_grad_(True)
    t.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda a, b: rotated_iou(a, b, kind), (p, t))


DEGENERATE = {
    "zero_width": ([1.0, 1.0, 0.0, 2.0, 0.3], [1.0, 1.0, 2.0, 2.0, 0.0]),
    "zero_width_axis_aligned": ([1.0, 1.0, 0.0, 2.0, 0.0], [1.0, 1.0, 2.0, 2.0, 0.0]),
    "both_zero_width": ([1.0, 1.0, 0.0, 2.0, 0.3], [1.5, 1.0, 0.0, 2.0, 0.3]),
    "identical": ([1.0, 1.0, 2.0, 1.0, 0.5], [1.0, 1.0, 2.0, 1.0, 0.5]),
    "far_apart": ([0.0, 0.0, 1.0, 1.0, 0.0], [1e4, 1e4, 1.0, 1.0, 0.2]),
    "zero_area_enclosing": ([1.0, 1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0, 0.0]),
    "all_zero": ([0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]),
}


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("case", sorted(DEGENERATE))
@pytest.mark.parametrize("kind", ROTATED_IOU_KINDS)
def test_degenerate_finite(kind, case, dtype):
    p = torch.tensor(DEGENERATE[case][0], dtype=dtype, requires_grad=True)
    t = torch.tensor(DEGENERATE[case][1], dtype=dtype, requires_grad=True)
    loss = rotated_iou_loss(p, t, kind)
    loss.backward()
    assert torch.isfinite(loss)
    assert torch.isfinite(p.grad).all() and torch.isfinite(t.grad).all()


def test_degenerate_values():
    same = torch.tensor([1.0, 1.0, 2.0, 1.0, 0.5])
    assert rotated_iou(same, same).item() == pytest.approx(1.0, abs=1e-3)  # eps-limited
    far = rotated_iou(torch.tensor([0.0, 0, 1, 1, 0]), torch.tensor([1e4, 1e4, 1, 1, 0.2]))
    assert far.item() == pytest.approx(0.0, abs=1e-6)


def test_bad_shape():
    with pytest.raises(ValueError, match="xywhr"):
        rotated_iou(torch.rand(3, 4), torch.rand(3, 4))
    with pytest.raises(ValueError, match="unknown kind"):
        rotated_iou(torch.rand(3, 5), torch.rand(3, 5), "kld")
