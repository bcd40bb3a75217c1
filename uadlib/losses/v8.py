"""The YOLOv8 anchor-free detection objective: task-aligned assignment, IoU-family box term, DFL, BCE."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import torch
import torch.nn.functional as F

from uadlib.losses.assigner import TaskAlignedAssigner
from uadlib.losses.dfl import dfl_decode, distribution_focal_loss
from uadlib.losses.targets import flatten_maps, pad_targets, resolve_head, resolve_hyp, strides_of
from uadlib.ops.anchors import bbox2dist, dist2bbox, make_anchors
from uadlib.ops.iou import IOU_KINDS, aligned_iou


class DetectionLoss:
    """YOLOv8 detection loss ``box * L_box + cls * L_cls + dfl * L_dfl``.

    With ``S = sum of all target scores`` (at least 1) and ``w_a`` the target-score sum of anchor
    ``a`` (zero for background anchors):

    - ``L_box = sum_a w_a (1 - IoU_kind(pred_a, target_a)) / S`` (CIoU by default, any of
      :data:`uadlib.ops.iou.IOU_KINDS` via ``iou_type``),
    - ``L_dfl = sum_a w_a DFL(pred_a, ltrb_a) / S``, distribution focal loss over ``reg_max`` bins,
    - ``L_cls = sum_{a,c} BCE(logit_ac, target_score_ac) / S``,

    targets from :class:`uadlib.losses.assigner.TaskAlignedAssigner` (topk 10, alpha 0.5,
    beta 6.0). Boxes are compared in grid units of each anchor's level.

    ``loss(train_out, batch) -> (loss_sum, loss_items)``: ``loss_items`` (3,) are the gained
    (box, cls, dfl) terms, detached; ``loss_sum`` (3,) is ``loss_items * batch_size`` with gradient,
    so training backpropagates ``loss_sum.sum()``.

    Args:
        model: a model with ``.head`` (or the head itself) exposing ``nc``, ``reg_max``, ``stride``
            and ``no`` (= 4 reg_max + nc).
        **hyp: overrides of :attr:`DEFAULTS`.
    """

    DEFAULTS: Mapping[str, Any] = MappingProxyType(
        {"box": 7.5, "cls": 0.5, "dfl": 1.5, "iou_type": "ciou", "topk": 10, "alpha": 0.5, "beta": 6.0}
    )
    loss_names = ("box_loss", "cls_loss", "dfl_loss")
    iou_kinds: Sequence[str] = IOU_KINDS
    extra_channels = 0  # channels after the class logits in each train map (the OBB angle)

    def __init__(self, model: Any, **hyp: Any):
        owner = type(self).__name__
        self.hyp = resolve_hyp(self.DEFAULTS, hyp, owner)
        if self.hyp["iou_type"] not in self.iou_kinds:
            raise ValueError(f"{owner}: iou_type {self.hyp['iou_type']!r} not in {tuple(self.iou_kinds)}")
        head = resolve_head(model, ("nc", "reg_max", "stride", "no"), owner)
        self.nc, self.reg_max = int(head.nc), int(head.reg_max)
        self.channels = 4 * self.reg_max + self.nc + self.extra_channels
        if int(head.no) + self.extra_channels != self.channels:
            raise ValueError(f"{owner}: head.no = {head.no} but 4 * reg_max + nc = {self.channels}")
        self.strides = strides_of(head, owner)
        self.assigner = self.make_assigner()

    def make_assigner(self) -> TaskAlignedAssigner:
        return TaskAlignedAssigner(self.nc, self.hyp["topk"], self.hyp["alpha"], self.hyp["beta"])

    def _anchors(self, maps: Sequence[torch.Tensor]):
        """Anchor points (A, 2) and strides (A, 1) in grid units, and the input (height, width) in pixels."""
        if len(maps) != len(self.strides):
            raise ValueError(f"{type(self).__name__}: {len(maps)} maps for {len(self.strides)} head strides")
        shapes = [(x.shape[2], x.shape[3]) for x in maps]  # (B, C, H, W) maps
        points, stride = make_anchors(shapes, self.strides, 0.5, torch.float32, maps[0].device)
        image_hw = (shapes[0][0] * self.strides[0], shapes[0][1] * self.strides[0])
        return points, stride, image_hw

    def _finish(self, box: torch.Tensor, cls: torch.Tensor, dfl: torch.Tensor, batch_size: int):
        items = torch.stack((box * self.hyp["box"], cls * self.hyp["cls"], dfl * self.hyp["dfl"]))
        return items * batch_size, items.detach()

    def __call__(
        self, train_out: Sequence[torch.Tensor], batch: Mapping[str, torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        owner = type(self).__name__
        flat = flatten_maps(train_out, self.channels, owner).float()  # (B, A, no)
        bs = flat.shape[0]
        dist, logits = flat.split((4 * self.reg_max, self.nc), -1)
        dist = dist.contiguous()  # one copy here instead of one in each softmax over the bins
        points, stride, image_hw = self._anchors(train_out)
        labels, gt_boxes, valid = pad_targets(batch, bs, image_hw, 4, flat.device, owner, self.nc)

        pred_boxes = dist2bbox(dfl_decode(dist, self.reg_max), points, xywh=False)  # xyxy, grid units
        assign = self.assigner(
            logits.detach().sigmoid(), pred_boxes.detach() * stride, points * stride, labels, gt_boxes, valid
        )
        score_sum = assign.scores.sum().clamp(min=1)
        cls = F.binary_cross_entropy_with_logits(logits, assign.scores, reduction="sum") / score_sum

        # Dense over all anchors: background anchors have weight 0, so no boolean indexing is needed.
        weight = assign.scores.sum(-1)  # (B, A)
        target = assign.bboxes / stride
        iou = aligned_iou(pred_boxes, target, kind=self.hyp["iou_type"])
        box = ((1.0 - iou) * weight).sum() / score_sum
        ltrb = bbox2dist(points, target, self.reg_max - 1)
        dfl = (distribution_focal_loss(dist, ltrb, self.reg_max) * weight).sum() / score_sum
        return self._finish(box, cls, dfl, bs)
