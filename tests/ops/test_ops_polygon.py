"""Exact rotated-box IoU: analytic cases and an independent scalar Sutherland-Hodgman reference."""

import math

import pytest
import torch

from uadlib.core.boxes import xywh2xyxy
from uadlib.ops.boxes import box_iou
from uadlib.ops.polygon import obb_intersection_area, pairwise_polygon_iou, polygon_iou


def _corners(box):
    cx, cy, w, h, r = box
    c, s = math.cos(r), math.sin(r)
    pts = [(w / 2, h / 2), (-w / 2, h / 2), (-w / 2, -h / 2), (w / 2, -h / 2)]
    return [(cx + x * c - y * s, cy + x * s + y * c) for x, y in pts]


def _naive_area(b1, b2):
    """Scalar Sutherland-Hodgman clip of box 1 by box 2, then the shoelace area (float64)."""
    poly = _corners(b1)
    clip = _corners(b2)
    for k in range(4):
        ax, ay = clip[k]
        bx, by = clip[(k + 1) % 4]

        def side(p, ax=ax, ay=ay, bx=bx, by=by):
            return (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax)

        out = []
        for i in range(len(poly)):
            cur, nxt = poly[i], poly[(i + 1) % len(poly)]
            dc, dn = side(cur), side(nxt)
            if dc >= 0:
                out.append(cur)
            if (dc >= 0) != (dn >= 0):
                t = dc / (dc - dn)
                out.append((cur[0] + t * (nxt[0] - cur[0]), cur[1] + t * (nxt[1] - cur[1])))
        poly = out
        if not poly:
            return 0.0
    return (
        abs(
            sum(
                poly[i][0] * poly[(i + 1) % len(poly)][1] - poly[(i + 1) % len(poly)][0] * poly[i][1]
                for i in range(len(poly))
            )
        )
        / 2
    )


def _random_boxes(n, seed, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    xy = torch.rand(n, 2, generator=g, dtype=dtype) * 60
    wh = torch.rand(n, 2, generator=g, dtype=dtype) * 40 + 0.5
    r = (torch.rand(n, 1, generator=g, dtype=dtype) - 0.5) * 2 * math.pi
    return torch.cat((xy, wh, r), 1)


@pytest.mark.parametrize("theta", [i * math.pi / 24 for i in range(1, 12)])
def test_concentric_unit_squares_closed_form(theta):
    # two unit squares about one centre, rotated by theta: each of the 4 cut corners of one square
    # is a right triangle with legs (s + c - 1) / (2 s) and (s + c - 1) / (2 c)
    s, c = math.sin(theta), math.cos(theta)
    inter = 1 - (s + c - 1) ** 2 / (2 * s * c)
    a = torch.tensor([[512.0, 384.0, 1.0, 1.0, 0.7]], dtype=torch.float64)
    b = a.clone()
    b[0, 4] += theta
    assert obb_intersection_area(a, b).item() == pytest.approx(inter, abs=1e-9)
    assert polygon_iou(a, b).item() == pytest.approx(inter / (2 - inter), abs=1e-6)


def test_45_degrees_is_one_over_sqrt2():
    # the intersection is the regular octagon of inradius 1/2: area 2 (sqrt 2 - 1), IoU 1 / sqrt 2
    a = torch.tensor([[3.0, -2.0, 1.0, 1.0, 0.0]])
    b = torch.tensor([[3.0, -2.0, 1.0, 1.0, math.pi / 4]])
    assert polygon_iou(a, b).item() == pytest.approx(1 / math.sqrt(2), abs=1e-5)


def test_identical_boxes_give_one_float32():
    boxes = _random_boxes(64, 1).float()
    boxes[:, :2] += 3000  # large pixel coordinates
    iou = polygon_iou(boxes, boxes)
    assert torch.allclose(iou, torch.ones_like(iou), atol=1e-5)
    assert torch.allclose(pairwise_polygon_iou(boxes, boxes).diag(), torch.ones(64), atol=1e-5)


def test_contained_gives_area_ratio():
    big = torch.tensor([[10.0, 10.0, 10.0, 8.0, 0.3]], dtype=torch.float64)
    small = torch.tensor([[11.0, 9.5, 2.0, 1.0, -1.1]], dtype=torch.float64)
    assert polygon_iou(big, small).item() == pytest.approx(2.0 / 80.0, abs=1e-9)
    assert obb_intersection_area(small, big).item() == pytest.approx(2.0, abs=1e-9)


def test_disjoint_and_touching_give_zero():
    a = torch.tensor([[0.5, 0.5, 1.0, 1.0, 0.0]] * 3)
    b = torch.tensor([[5.0, 5.0, 2.0, 1.0, 0.4], [1.5, 0.5, 1.0, 1.0, 0.0], [1.5, 1.5, 1.0, 1.0, 0.0]])
    # far apart; sharing an edge; sharing a corner
    assert torch.allclose(polygon_iou(a, b), torch.zeros(3), atol=1e-6)
    # a diamond touching the square's corner from outside
    diamond = torch.tensor([[1.0 + math.sqrt(0.5), 1.0, 1.0, 1.0, math.pi / 4]])
    assert polygon_iou(a[:1], diamond).item() == pytest.approx(0.0, abs=1e-6)


def test_degenerate_boxes_no_nan():
    boxes = torch.tensor(
        [[0.0, 0.0, 0.0, 5.0, 0.2], [0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 3.0, 4.0, 0.1], [0.0, 0.0, 3.0, 4.0, 0.1]]
    )
    iou = pairwise_polygon_iou(boxes, boxes)
    assert torch.isfinite(iou).all()
    assert torch.equal(iou[:2], torch.zeros(2, 4)) and torch.equal(iou[:, :2], torch.zeros(4, 2))
    assert iou[2, 3].item() == pytest.approx(1.0, abs=1e-5)


def test_axis_aligned_equals_box_iou():
    boxes = _random_boxes(150, 2).float()
    boxes[:, 4] = 0
    ref = box_iou(xywh2xyxy(boxes[:, :4]), xywh2xyxy(boxes[:, :4]))
    assert torch.allclose(pairwise_polygon_iou(boxes, boxes), ref, atol=1e-5)
    # a quarter turn swaps width and height
    turned = torch.cat((boxes[:, :2], boxes[:, 3:4], boxes[:, 2:3], torch.full_like(boxes[:, :1], math.pi / 2)), 1)
    assert torch.allclose(pairwise_polygon_iou(turned, boxes), ref, atol=1e-5)


def test_random_pairs_match_naive_clipping():
    a, b = _random_boxes(300, 3), _random_boxes(300, 4)
    got = obb_intersection_area(a, b)
    ref = torch.tensor([_naive_area(x.tolist(), y.tolist()) for x, y in zip(a, b)], dtype=torch.float64)
    assert torch.allclose(got, ref, atol=1e-7)
    assert (ref > 0).sum() > 50  # the sample really exercises overlaps


def test_pairwise_matches_elementwise_and_symmetry():
    a, b = _random_boxes(40, 5).float(), _random_boxes(30, 6).float()
    pw = pairwise_polygon_iou(a, b, max_pairs=97)  # several pair batches
    ew = polygon_iou(a[:, None, :].expand(-1, 30, -1), b[None, :, :].expand(40, -1, -1))
    assert torch.allclose(pw, ew, atol=1e-6)
    assert torch.allclose(pw, pairwise_polygon_iou(b, a).T, atol=1e-5)
    assert pairwise_polygon_iou(a[:0], b).shape == (0, 30)


def test_bad_input_raises():
    with pytest.raises(ValueError, match=r"\(\.\.\., 5\)"):
        polygon_iou(torch.zeros(3, 4), torch.zeros(3, 4))
    with pytest.raises(ValueError, match="pairwise"):
        pairwise_polygon_iou(torch.zeros(2, 3, 5), torch.zeros(3, 5))


def test_near_coincident_edges_float32_stay_accurate():
    # same angle, edges offset by 1e-6 .. 1e-2 of a pixel at large coordinates: the regime where
    # rounding could count a shared edge twice or not at all
    g = torch.Generator().manual_seed(7)
    n = 400
    a = _random_boxes(n, 8)
    a[:, :2] += 2000
    b = a.clone()
    b[:, 2] = torch.where(torch.arange(n) % 2 == 0, a[:, 2], a[:, 2] * torch.rand(n, generator=g, dtype=a.dtype))
    offset = 10.0 ** -torch.randint(2, 7, (n,), generator=g).to(a.dtype) * torch.sign(torch.randn(n, generator=g))
    du = (a[:, 2] - b[:, 2]) / 2 + offset  # right edges nearly coincide
    b[:, 0] += du * torch.cos(a[:, 4])
    b[:, 1] += du * torch.sin(a[:, 4])
    a32, b32 = a.float(), b.float()
    ref = torch.tensor(
        [_naive_area(x.tolist(), y.tolist()) for x, y in zip(a32.double(), b32.double())], dtype=torch.float64
    )
    got = obb_intersection_area(a32, b32).double()
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - ref
    assert ((got - ref).abs() / union).max() < 1e-4
