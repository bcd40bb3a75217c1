"""Task-aligned assigners against a loop-per-box reference written from TOOD's description."""

import math

import pytest
import torch

from uadlib.losses import RotatedTaskAlignedAssigner, TaskAlignedAssigner
from uadlib.ops.anchors import make_anchors
from uadlib.ops.iou import aligned_iou
from uadlib.ops.obb import probiou, xywhr2corners


def _naive_assign(scores, preds, points, labels, gts, valid, topk, alpha, beta, inside, overlap):
    """Loops over images, boxes and anchors. Returns target scores (B, A, nc) and the assigned box index."""
    b, a, nc = scores.shape
    out = torch.zeros(b, a, nc, dtype=torch.float64)
    assigned = torch.full((b, a), -1)
    for i in range(b):
        boxes = [g for g in range(gts.shape[1]) if valid[i, g, 0]]
        metric, ov, claims = {}, {}, {}
        for g in boxes:
            cls = int(labels[i, g, 0])
            for j in range(a):
                if inside(points[j], gts[i, g]):
                    u = max(float(overlap(gts[i, g], preds[i, j])), 0.0)
                    ov[g, j] = u
                    metric[g, j] = float(scores[i, j, cls]) ** alpha * u**beta
            ranked = sorted((j for j in range(a) if (g, j) in metric), key=lambda j: -metric[g, j])
            for j in ranked[:topk]:
                claims.setdefault(j, []).append(g)
        final = {}
        for j, gs in claims.items():
            if len(gs) == 1:
                final[j] = gs[0]
            else:  # highest overlap among all boxes containing the anchor
                final[j] = max((g for g in boxes if (g, j) in ov), key=lambda g: (ov[g, j], -g))
        for g in boxes:
            mine = [j for j, gg in final.items() if gg == g]
            if not mine:
                continue
            best_m = max(metric[g, j] for j in mine)
            best_u = max(ov[g, j] for j in mine)
            for j in mine:
                out[i, j, int(labels[i, g, 0])] = metric[g, j] * best_u / (best_m + 1e-9)
                assigned[i, j] = g
    return out, assigned


def _inside_aligned(p, g):
    return bool(p[0] > g[0] and p[0] < g[2] and p[1] > g[1] and p[1] < g[3])


def _inside_polygon(p, g):
    # point in convex polygon by the signs of cross products (independent of the projection test)
    c = xywhr2corners(g.double())
    signs = []
    for k in range(4):
        e = c[(k + 1) % 4] - c[k]
        q = p.double() - c[k]
        signs.append(float(e[0] * q[1] - e[1] * q[0]))
    return all(s >= 0 for s in signs) or all(s <= 0 for s in signs)


def _scene(rotated, seed, b=2, m=3, nc=3):
    g = torch.Generator().manual_seed(seed)
    points, _ = make_anchors([(6, 6), (3, 3)], [8.0, 16.0])
    stride = torch.cat((torch.full((36, 1), 8.0), torch.full((9, 1), 16.0)))
    points = points * stride  # pixels, 48 x 48 image
    ctr = torch.rand(b, m, 2, generator=g) * 28 + 10
    wh = torch.rand(b, m, 2, generator=g) * 20 + 10
    if rotated:
        gts = torch.cat((ctr, wh, torch.rand(b, m, 1, generator=g) * 2 - 1), -1)
    else:
        gts = torch.cat((ctr - wh / 2, ctr + wh / 2), -1)
    a = points.shape[0]
    p_ctr = points[None] + torch.randn(b, a, 2, generator=g) * 3
    p_wh = torch.rand(b, a, 2, generator=g) * 20 + 8
    if rotated:
        preds = torch.cat((p_ctr, p_wh, torch.rand(b, a, 1, generator=g) * 2 - 1), -1)
    else:
        preds = torch.cat((p_ctr - p_wh / 2, p_ctr + p_wh / 2), -1)
    scores = torch.rand(b, a, nc, generator=g) * 0.9 + 0.05
    labels = torch.randint(0, nc, (b, m, 1), generator=g).float()
    valid = torch.ones(b, m, 1, dtype=torch.bool)
    valid[1, 2] = False  # a padded slot
    gts[1, 2] = 0.0
    return scores, preds, points, labels, gts, valid


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("rotated", [False, True])
def test_matches_naive(rotated, seed):
    scores, preds, points, labels, gts, valid = _scene(rotated, seed)
    topk, alpha, beta = 4, 0.5, 6.0
    if rotated:
        asg = RotatedTaskAlignedAssigner(3, topk, alpha, beta)
        ref, who = _naive_assign(scores, preds, points, labels, gts, valid, topk, alpha, beta, _inside_polygon, probiou)
    else:
        asg = TaskAlignedAssigner(3, topk, alpha, beta)
        ref, who = _naive_assign(
            scores,
            preds,
            points,
            labels,
            gts,
            valid,
            topk,
            alpha,
            beta,
            _inside_aligned,
            lambda x, y: aligned_iou(x, y, "ciou"),
        )
    out = asg(scores, preds, points, labels, gts, valid)
    assert torch.allclose(out.scores.double(), ref, atol=1e-6, rtol=1e-4)
    scored = ref.sum(-1) > 0
    assert scored.any()
    assert torch.equal(out.gt_idx[scored], who[scored])
    assert out.fg[scored].all()
    expected_boxes = gts[torch.arange(2)[:, None].expand_as(out.gt_idx), out.gt_idx]
    assert torch.equal(out.bboxes[scored], expected_boxes[scored])
    assert torch.equal(out.labels[scored], labels[..., 0].long().gather(1, out.gt_idx)[scored])


def test_no_boxes_anywhere():
    scores, preds, points, labels, gts, valid = _scene(False, 0)
    valid[:] = False
    out = TaskAlignedAssigner(3)(scores, preds, points, labels, gts, valid)
    assert not out.fg.any() and out.scores.abs().sum() == 0


def test_image_without_boxes_gets_nothing():
    scores, preds, points, labels, gts, valid = _scene(False, 1)
    valid[0] = False
    gts[0] = 0.0
    out = TaskAlignedAssigner(3)(scores, preds, points, labels, gts, valid)
    assert not out.fg[0].any() and out.scores[0].abs().sum() == 0
    assert out.fg[1].any()


def test_single_box_hand_case():
    # One 16x16 box covering four anchor centres; the prediction at anchor (12, 12) equals the box.
    points = torch.tensor([[4.0, 4.0], [12.0, 4.0], [4.0, 12.0], [12.0, 12.0], [28.0, 28.0]])
    gt = torch.tensor([[[2.0, 2.0, 18.0, 18.0]]])
    preds = torch.tensor(
        [
            [
                [0.0, 0.0, 8.0, 8.0],
                [8.0, 0.0, 16.0, 8.0],
                [0.0, 8.0, 8.0, 16.0],
                [2.0, 2.0, 18.0, 18.0],
                [24.0, 24.0, 32.0, 32.0],
            ]
        ]
    )
    scores = torch.full((1, 5, 2), 0.5)
    out = TaskAlignedAssigner(2, topk=2)(
        scores, preds, points, torch.tensor([[[1.0]]]), gt, torch.ones(1, 1, 1, dtype=torch.bool)
    )
    # anchors 0..3 are inside, anchor 4 is not; the perfect prediction has IoU 1 and the top metric
    assert out.fg[0].tolist()[4] is False
    assert out.fg[0, 3]
    assert out.scores[0, 3, 1].item() == pytest.approx(1.0, abs=1e-5)  # best anchor gets the best overlap
    assert out.scores[0, :, 0].abs().sum() == 0  # only the box's class is scored
    assert int(out.fg[0].sum()) == 2  # topk = 2
    ious = aligned_iou(preds[0, :4], gt[0].expand(4, 4), "ciou").clamp(min=0)
    second = int(ious[:3].argmax())
    expected = (0.5**0.5 * ious[second] ** 6) * 1.0 / (0.5**0.5 * 1.0)
    assert out.scores[0, second, 1].item() == pytest.approx(expected.item(), rel=1e-4)


def test_rotated_inside_hand():
    # a 4x2 box at the origin turned by 45 degrees: (1, 1) lies on its long axis (inside),
    # (1, -1) on its short axis at distance sqrt(2) > 1 (outside)
    box = torch.tensor([[[0.0, 0.0, 4.0, 2.0, math.pi / 4]]])
    pts = torch.tensor([[1.0, 1.0], [1.0, -1.0], [0.5, -0.5], [1.5, 1.5]])
    inside = RotatedTaskAlignedAssigner(1).inside(pts, box)[0, 0].tolist()
    assert inside == [True, False, True, False]
