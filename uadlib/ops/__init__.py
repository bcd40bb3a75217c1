"""Box math, anchors, decoding and NMS (pure torch, no torchvision).

``xywh2xyxy`` / ``xyxy2xywh`` are re-exported from :mod:`uadlib.core.boxes`, their one home.
"""

from uadlib.core.boxes import xywh2xyxy, xyxy2xywh
from uadlib.ops.anchors import dist2rbox
from uadlib.ops.boxes import box_iou
from uadlib.ops.nms import batched_nms, nms, non_max_suppression, non_max_suppression_obb, rotated_nms
from uadlib.ops.obb import pairwise_probiou, probiou, xywhr2corners
from uadlib.ops.polygon import pairwise_polygon_iou, polygon_iou

__all__ = [
    "batched_nms",
    "box_iou",
    "dist2rbox",
    "nms",
    "non_max_suppression",
    "non_max_suppression_obb",
    "pairwise_polygon_iou",
    "pairwise_probiou",
    "polygon_iou",
    "probiou",
    "rotated_nms",
    "xywh2xyxy",
    "xyxy2xywh",
    "xywhr2corners",
]
