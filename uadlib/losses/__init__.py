"""Training objectives: the IoU family, ProbIoU, DFL, task-aligned assigners and the v8 / v8-OBB / v5 losses.

- :class:`DetectionLoss` (YOLOv8 anchor-free), :class:`OBBLoss` (YOLOv8-OBB) and :class:`AnchorLoss`
  (YOLOv5 anchor-based), each ``Loss(model, **hyp)`` called as ``loss(train_out, batch) ->
  (loss_sum, loss_items)``.
- Box losses: :func:`bbox_iou_loss` (IoU, GIoU, DIoU, CIoU, EIoU, EfficiCIoU) and
  :func:`rotated_iou_loss` (ProbIoU, ProbIoU + CIoU or EIoU terms).
"""

from uadlib.losses.assigner import RotatedTaskAlignedAssigner, TaskAlignedAssigner
from uadlib.losses.dfl import dfl_decode
from uadlib.losses.iou import bbox_iou_loss, rotated_eiou_penalty, rotated_iou, rotated_iou_loss
from uadlib.losses.obb import OBBLoss, align_rbox_to_angle, rbox2dist
from uadlib.losses.v5 import AnchorLoss, v5_scaled_gains
from uadlib.losses.v8 import DetectionLoss
from uadlib.losses.v10 import DualAssignmentLoss

__all__ = [
    "AnchorLoss",
    "DetectionLoss",
    "DualAssignmentLoss",
    "OBBLoss",
    "RotatedTaskAlignedAssigner",
    "TaskAlignedAssigner",
    "align_rbox_to_angle",
    "bbox_iou_loss",
    "dfl_decode",
    "rbox2dist",
    "rotated_eiou_penalty",
    "rotated_iou",
    "rotated_iou_loss",
    "v5_scaled_gains",
]
