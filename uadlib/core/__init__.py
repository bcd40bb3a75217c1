"""The floor of the house: helpers that both halves import (numpy, OpenCV and the standard library).

Nothing here imports torch or any other ``uadlib`` package, so the training side and the
deployment side can both build on it without pulling each other in. ``import uadlib.core`` loads
the box conversions and atomic writes only; :mod:`uadlib.core.letterbox` (OpenCV) and
:mod:`uadlib.core.resources` (the shipped YAML files) are imported by name.
"""

from uadlib.core.boxes import corners2xywhr, corners2xyxy, xywh2xyxy, xywhr2corners, xyxy2corners, xyxy2xywh
from uadlib.core.files import atomic_write, increment_path

__all__ = [
    "atomic_write",
    "corners2xywhr",
    "corners2xyxy",
    "increment_path",
    "xywh2xyxy",
    "xywhr2corners",
    "xyxy2corners",
    "xyxy2xywh",
]
