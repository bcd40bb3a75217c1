"""OpenCV / numpy augmentations for detection and oriented-box training.

Pipeline of a training sample (:class:`uadlib.data.YOLODataset` with ``augment=True``):
mosaic (probability ``mosaic``) or letterbox -> random affine -> mixup (probability ``mixup``,
with a second sample made the same way) -> HSV -> flips. Every geometric step moves the boxes'
corners with the pixels; see ``docs/data.md`` for the rules that drop boxes.
"""

from .affine import apply_affine, crop_boxes, random_affine, random_affine_matrix, warp_image
from .defaults import DEFAULT_AUG, MAX_ASPECT, MIN_AREA_RATIO, MIN_BOX_SIDE, MIN_OBB_VISIBLE, merge_hyp
from .letterbox import PAD_VALUE, letterbox, rect_shapes, resize_long_side
from .mosaic import mosaic4
from .photometric import augment_hsv, flip_lr, flip_ud, mixup_images

__all__ = [
    "DEFAULT_AUG",
    "MAX_ASPECT",
    "MIN_AREA_RATIO",
    "MIN_BOX_SIDE",
    "MIN_OBB_VISIBLE",
    "PAD_VALUE",
    "apply_affine",
    "augment_hsv",
    "crop_boxes",
    "flip_lr",
    "flip_ud",
    "letterbox",
    "merge_hyp",
    "mixup_images",
    "mosaic4",
    "random_affine",
    "random_affine_matrix",
    "rect_shapes",
    "resize_long_side",
    "warp_image",
]
