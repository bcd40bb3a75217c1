"""Box math, anchors, decoding and NMS (pure torch, no torchvision).

``xywh2xyxy`` / ``xyxy2xywh`` are re-exported from :mod:`uadlib.core.boxes`, their one home.
"""

from uadlib.core.boxes import xywh2xyxy, xyxy2xywh
from uadlib.ops.anchors import bbox2dist, dist2bbox, dist2rbox, make_anchors
from uadlib.ops.boxes import box_area, box_iou
from uadlib.ops.nms import batched_nms, nms, non_max_suppression, non_max_suppression_obb, rotated_nms
from uadlib.ops.obb import pairwise_probiou, probiou, xywhr2corners
from uadlib.ops.polygon import obb_intersection_area, pairwise_polygon_iou, polygon_iou

__all__ = [
    "batched_nms",
    "bbox2dist",
    "box_area",
    "box_iou",
    "dist2bbox",
    "dist2rbox",
    "make_anchors",
    "nms",
    "non_max_suppression",
    "non_max_suppression_obb",
    "obb_intersection_area",
    "pairwise_polygon_iou",
    "pairwise_probiou",
    "polygon_iou",
    "probiou",
    "rotated_nms",
    "xywh2xyxy",
    "xyxy2xywh",
    "xywhr2corners",
]
