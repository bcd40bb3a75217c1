"""The YOLOv8-OBB objective: rotated task-aligned assignment, ProbIoU box term, DFL in the box frame."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import torch
import torch.nn.functional as F

from uadlib.losses.assigner import RotatedTaskAlignedAssigner
from uadlib.losses.dfl import dfl_decode, distribution_focal_loss
from uadlib.losses.iou import ROTATED_IOU_KINDS, rotated_iou
from uadlib.losses.targets import flatten_maps, pad_targets
from uadlib.losses.v8 import DetectionLoss
from uadlib.ops.anchors import dist2rbox


def align_rbox_to_angle(target: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Re-parameterise xywhr targets as the equivalent box whose angle is nearest to ``angle``.

    ``(w, h, theta)``, ``(h, w, theta + pi/2)`` and ``(w, h, theta + pi)`` are the same box; the
    one within pi/4 of the predicted angle is chosen, so that distances measured along the target's
    axes run along the prediction's axes (its l/r along the prediction's width axis).

    Args:
        target: (..., 5) xywhr; angle: (...,) reference angles (radians).
    """
    quarter = torch.round((angle - target[..., 4]) / (math.pi / 2))
    odd = torch.remainder(quarter, 2) == 1
    w = torch.where(odd, target[..., 3], target[..., 2])
    h = torch.where(odd, target[..., 2], target[..., 3])
    theta = target[..., 4] + quarter * (math.pi / 2)
    return torch.stack((target[..., 0], target[..., 1], w, h, theta), -1)


def rbox2dist(points: torch.Tensor, target: torch.Tensor, reg_max: int) -> torch.Tensor:
    """(A, 2) anchor points, (..., A, 5) xywhr -> (..., A, 4) ltrb distances along the box's axes.

    The inverse of :func:`uadlib.ops.anchors.dist2rbox`: the anchor's offset from the centre,
    rotated into the box frame, is ``((l - r) / 2, (t - b) / 2)`` and ``l + r = w``,
    ``t + b = h``. Clamped to the DFL range ``[0, reg_max - 0.01]``.
    """
    d = points - target[..., :2]
    cos, sin = torch.cos(target[..., 4]), torch.sin(target[..., 4])
    u = d[..., 0] * cos + d[..., 1] * sin
    v = -d[..., 0] * sin + d[..., 1] * cos
    half_w, half_h = target[..., 2] / 2, target[..., 3] / 2
    return torch.stack((half_w + u, half_h + v, half_w - u, half_h - v), -1).clamp(0, reg_max - 0.01)


class OBBLoss(DetectionLoss):
    """YOLOv8-OBB loss ``box * L_box + cls * L_cls + dfl * L_dfl`` for oriented boxes.

    As :class:`uadlib.losses.v8.DetectionLoss`, with: the rotated assigner (anchor inside the
    rotated box, ProbIoU in the alignment metric); ``L_box`` weighted ``1 - ProbIoU`` (paper 004,
    Eqs. 4-5; ``iou_type="probiou+eiou"`` adds the EIoU terms of Eq. 9, ``"probiou+ciou"`` the
    aspect term of Eqs. 6-8); ``L_dfl`` on the ltrb distances measured along the target box's own
    axes (the frame the head's distances live in), after re-parameterising the target to the
    equivalent box nearest the predicted angle. Ground-truth boxes narrower or lower than 2 px are
    ignored, as in the reference. The angle is learnt through the box term only.

    Each train map is (B, 4 reg_max + nc + 1, H, W), the last channel the angle in radians,
    ``(sigmoid(logit) - 0.25) pi``, as :class:`uadlib.nn.head.OBB` and the reference emit it in
    train mode; ``angle_is_logit=True`` accepts the raw logit instead and applies that mapping.
    Batch ``bboxes`` are (N, 5) normalised xywh + angle.
    """

    DEFAULTS: Mapping[str, Any] = MappingProxyType(
        {
            "box": 7.5,
            "cls": 0.5,
            "dfl": 1.5,
            "iou_type": "probiou",
            "topk": 10,
            "alpha": 0.5,
            "beta": 6.0,
            "min_size": 2.0,
        }
    )
    iou_kinds = ROTATED_IOU_KINDS
    extra_channels = 1

    def __init__(self, model: Any, *, angle_is_logit: bool = False, **hyp: Any):
        super().__init__(model, **hyp)
        self.angle_is_logit = angle_is_logit

    def make_assigner(self) -> RotatedTaskAlignedAssigner:
        return RotatedTaskAlignedAssigner(self.nc, self.hyp["topk"], self.hyp["alpha"], self.hyp["beta"])

    def __call__(
        self, train_out: Sequence[torch.Tensor], batch: Mapping[str, torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        owner = type(self).__name__
        flat = flatten_maps(train_out, self.channels, owner).float()  # (B, A, no + 1)
        bs = flat.shape[0]
        dist, logits, angle = flat.split((4 * self.reg_max, self.nc, 1), -1)
        dist = dist.contiguous()  # one copy here instead of one in each softmax over the bins
        if self.angle_is_logit:
            angle = (angle.sigmoid() - 0.25) * math.pi  # (B, A, 1)
        points, stride, image_hw = self._anchors(train_out)
        labels, gt_boxes, valid = pad_targets(batch, bs, image_hw, 5, flat.device, owner, self.nc)
        # Tiny boxes are masked out rather than removed: no data-dependent shapes.
        valid = valid & (gt_boxes[..., 2:4] >= self.hyp["min_size"]).all(-1, keepdim=True)

        pred_boxes = torch.cat((dist2rbox(dfl_decode(dist, self.reg_max), angle, points), angle), -1)
        scale = torch.cat((stride.expand(-1, 4), torch.ones_like(stride)), -1)  # xywh only
        assign = self.assigner(
            logits.detach().sigmoid(), pred_boxes.detach() * scale, points * stride, labels, gt_boxes, valid
        )
        score_sum = assign.scores.sum().clamp(min=1)
        cls = F.binary_cross_entropy_with_logits(logits, assign.scores, reduction="sum") / score_sum

        weight = assign.scores.sum(-1)  # (B, A), zero for background
        target = align_rbox_to_angle(assign.bboxes / scale, angle.detach().squeeze(-1))
        iou = rotated_iou(pred_boxes, target, kind=self.hyp["iou_type"])
        box = ((1.0 - iou) * weight).sum() / score_sum
        ltrb = rbox2dist(points, target, self.reg_max - 1)
        dfl = (distribution_focal_loss(dist, ltrb, self.reg_max) * weight).sum() / score_sum
        return self._finish(box, cls, dfl, bs)
