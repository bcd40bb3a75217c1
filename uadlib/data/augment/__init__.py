"""OpenCV / numpy augmentations for detection and oriented-box training.

Pipeline of a training sample (:class:`uadlib.data.YOLODataset` with ``augment=True``):
mosaic (probability ``mosaic``) or letterbox -> random affine -> mixup (probability ``mixup``,
with a second sample made the same way) -> HSV -> flips. Every geometric step moves the boxes'
corners with the pixels; see ``docs/data.md`` for the rules that drop boxes.
"""

from .defaults import DEFAULT_AUG
from .letterbox import letterbox
from .photometric import flip_lr

__all__ = [
    "DEFAULT_AUG",
    "flip_lr",
    "letterbox",
]
