"""Reading image files the one way both halves do: bytes through numpy, decoded by OpenCV."""

from __future__ import annotations

import os

import cv2
import numpy as np


def read_image(path: str | os.PathLike) -> np.ndarray | None:
    """Decode an image file to H x W x 3 uint8 BGR, or None when it cannot be decoded.

    Training data, validation and the runtime all read images here, so they decode alike (OpenCV's
    ``IMREAD_COLOR``: EXIF orientation applied, gray and alpha converted, 16-bit reduced to 8); the
    bytes are read with numpy so that non-ASCII paths work on every platform.
    """
    try:
        data = np.fromfile(str(path), dtype=np.uint8)
    except OSError:
        return None
    if data.size == 0:
        return None
    return cv2.imdecode(data, cv2.IMREAD_COLOR)
