"""The deployment side's detector: an exported ONNX file run with numpy, OpenCV and onnxruntime only.

``Detector(path)(bgr_image)`` letterboxes the image exactly as validation did, runs the model,
decodes and suppresses in numpy, and returns the detections in the image's pixels. Nothing here
imports torch (a test runs it with torch made unimportable). See ``docs/deployment.md``.
"""

from uadlib.core.images import read_image
from uadlib.runtime.base import DetectorBase
from uadlib.runtime.decode import OutputLayout, infer_layout, to_canonical
from uadlib.runtime.detector import Detector
from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.image import as_bgr8
from uadlib.runtime.iou import box_iou, pairwise_probiou, probiou
from uadlib.runtime.nms import batched_nms, greedy_nms, nms, non_max_suppression, non_max_suppression_obb, rotated_nms
from uadlib.runtime.polygon import pairwise_polygon_iou, polygon_iou
from uadlib.runtime.preprocess import LetterboxMap, letterbox_to, to_input
from uadlib.runtime.results import Detection, ImageResult, OrientedDetection, Timing

__all__ = [
    "Detection",
    "Detector",
    "DetectorBase",
    "ImageResult",
    "LetterboxMap",
    "OrientedDetection",
    "OutputLayout",
    "RuntimeInputError",
    "Timing",
    "as_bgr8",
    "batched_nms",
    "box_iou",
    "greedy_nms",
    "infer_layout",
    "letterbox_to",
    "nms",
    "non_max_suppression",
    "non_max_suppression_obb",
    "pairwise_polygon_iou",
    "pairwise_probiou",
    "polygon_iou",
    "probiou",
    "read_image",
    "rotated_nms",
    "to_canonical",
    "to_input",
]
