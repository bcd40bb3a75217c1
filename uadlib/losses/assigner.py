"""Task-aligned label assignment (Feng et al., TOOD, 2021), axis-aligned and rotated.

For every ground-truth box ``g`` and anchor ``a`` whose centre lies inside ``g``, the alignment
metric is ``t = s^alpha * u^beta`` (TOOD Eq. 1): ``s`` is the predicted score of ``g``'s class at
``a`` and ``u`` the overlap of the predicted box at ``a`` with ``g`` (CIoU clamped at zero for the
axis-aligned assigner, as the de-facto YOLOv8 does; ProbIoU for the rotated one). Each box takes
its ``topk`` anchors by ``t``; an anchor taken by several boxes goes to the box it overlaps most.
The positive anchor's target score is its class one-hot times the normalised metric
``t / max_g(t) * max_g(u)`` (TOOD Eq. 10's normalisation): the best anchor of each box gets that
box's best overlap, the others proportionally less.

Everything is dense over ``(B, M, A)`` (images x padded boxes x anchors): no loops over boxes or
anchors, no host syncs; padded box slots are masked out, so images (or whole batches) without
boxes need no special path.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from uadlib.ops.iou import aligned_iou
from uadlib.ops.obb import probiou


class Assignment(NamedTuple):
    """Per-anchor targets: labels (B, A) long, bboxes (B, A, 4|5), scores (B, A, nc), fg (B, A) bool,
    gt_idx (B, A) long (the assigned box slot; 0 for background anchors)."""

    labels: torch.Tensor
    bboxes: torch.Tensor
    scores: torch.Tensor
    fg: torch.Tensor
    gt_idx: torch.Tensor


class TaskAlignedAssigner:
    """TOOD task-aligned assigner for axis-aligned xyxy boxes (TOOD Eqs. 1 and 10).

    Args:
        nc: number of classes.
        topk: candidates per ground-truth box (10 in YOLOv8).
        alpha, beta: exponents of the score and the overlap in the alignment metric (0.5, 6.0).
        iou_kind: overlap measure of :func:`uadlib.ops.iou.aligned_iou` ("ciou" in YOLOv8).
    """

    box_dim = 4

    def __init__(
        self, nc: int, topk: int = 10, alpha: float = 0.5, beta: float = 6.0, iou_kind: str = "ciou", eps: float = 1e-9
    ):
        if topk < 1:
            raise ValueError(f"TaskAlignedAssigner: topk must be >= 1, got {topk}")
        self.nc, self.topk, self.alpha, self.beta, self.eps = nc, topk, alpha, beta, eps
        self.iou_kind = iou_kind

    def inside(self, points: torch.Tensor, gt_boxes: torch.Tensor) -> torch.Tensor:
        """(A, 2) anchor centres, (B, M, 4) xyxy -> (B, M, A): centre strictly inside the box."""
        x, y = points[:, 0], points[:, 1]  # (A,)
        x1, y1, x2, y2 = (gt_boxes[..., i : i + 1] for i in range(4))  # (B, M, 1) each
        return ((x - x1) > self.eps) & ((y - y1) > self.eps) & ((x2 - x) > self.eps) & ((y2 - y) > self.eps)

    def overlaps(self, gt_boxes: torch.Tensor, pred_boxes: torch.Tensor) -> torch.Tensor:
        """(B, M, 4) ground truth, (B, A, 4) predictions -> (B, M, A) overlap."""
        return aligned_iou(gt_boxes[:, :, None], pred_boxes[:, None], kind=self.iou_kind)

    @torch.no_grad()
    def __call__(
        self,
        pred_scores: torch.Tensor,
        pred_boxes: torch.Tensor,
        points: torch.Tensor,
        gt_labels: torch.Tensor,
        gt_boxes: torch.Tensor,
        gt_valid: torch.Tensor,
    ) -> Assignment:
        """Assign anchors to ground truth.

        Args:
            pred_scores: (B, A, nc) class probabilities (after the sigmoid).
            pred_boxes: (B, A, 4|5) predicted boxes, in the same units as ``gt_boxes``.
            points: (A, 2) anchor centres, same units.
            gt_labels: (B, M, 1) class ids; gt_boxes: (B, M, 4|5); gt_valid: (B, M, 1) bool.
        """
        b, m = gt_boxes.shape[:2]
        a = points.shape[0]
        valid = self.inside(points, gt_boxes) & gt_valid.bool()  # (B, M, A)
        overlaps = self.overlaps(gt_boxes, pred_boxes).clamp(min=0) * valid
        cls_idx = gt_labels.long().clamp(0, self.nc - 1).expand(b, m, a)
        scores = pred_scores.transpose(1, 2).gather(1, cls_idx) * valid  # score of the box's class
        metric = scores.pow(self.alpha) * overlaps.pow(self.beta)

        top = metric.topk(min(self.topk, a), dim=-1).indices  # (B, M, k)
        pos = torch.zeros_like(valid).scatter_(-1, top, True) & valid

        # An anchor claimed by several boxes keeps only the box with the highest overlap.
        multi = pos.sum(1, keepdim=True) > 1  # (B, 1, A)
        best = overlaps.max(1, keepdim=True).indices  # (B, 1, A); first box on ties
        slots = torch.arange(m, device=best.device)[None, :, None]
        pos = torch.where(multi, slots == best, pos)
        fg = pos.any(1)  # (B, A)
        gt_idx = (pos * slots).sum(1)  # (B, A): the one positive slot; 0 where background

        labels = gt_labels.long().squeeze(-1).gather(1, gt_idx).clamp(0, self.nc - 1)
        boxes = gt_boxes.gather(1, gt_idx[..., None].expand(-1, -1, gt_boxes.shape[-1]))
        target_scores = torch.zeros(b, a, self.nc, dtype=metric.dtype, device=metric.device)
        target_scores.scatter_(-1, labels[..., None], fg[..., None].to(metric.dtype))

        metric = metric * pos
        best_metric = metric.amax(-1, keepdim=True)  # (B, M, 1)
        best_overlap = (overlaps * pos).amax(-1, keepdim=True)
        norm = (metric * best_overlap / (best_metric + self.eps)).amax(1)  # (B, A)
        return Assignment(labels, boxes, target_scores * norm[..., None], fg, gt_idx)


class RotatedTaskAlignedAssigner(TaskAlignedAssigner):
    """Task-aligned assigner for oriented xywhr boxes: ProbIoU overlap (paper 004, Eqs. 4-5), and an
    anchor is inside a box when its offset from the centre, projected onto the box's width and height
    axes, lies within the half-extents."""

    box_dim = 5

    def inside(self, points: torch.Tensor, gt_boxes: torch.Tensor) -> torch.Tensor:
        """(A, 2) anchor centres, (B, M, 5) xywhr -> (B, M, A)."""
        d = points[None, None] - gt_boxes[:, :, None, :2]  # (B, M, A, 2)
        cos = torch.cos(gt_boxes[..., 4])[..., None]
        sin = torch.sin(gt_boxes[..., 4])[..., None]
        u = d[..., 0] * cos + d[..., 1] * sin  # along the width axis
        v = -d[..., 0] * sin + d[..., 1] * cos  # along the height axis
        half_w, half_h = gt_boxes[..., 2:3] / 2, gt_boxes[..., 3:4] / 2
        return (u.abs() <= half_w) & (v.abs() <= half_h) & (half_w > 0) & (half_h > 0)

    def overlaps(self, gt_boxes: torch.Tensor, pred_boxes: torch.Tensor) -> torch.Tensor:
        return probiou(gt_boxes[:, :, None], pred_boxes[:, None])
