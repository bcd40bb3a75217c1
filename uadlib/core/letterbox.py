"""Resizing and letterboxing (aspect-preserving resize, then constant padding to a target shape).

Shared by both halves: the training/validation dataset (:mod:`uadlib.data.augment` re-exports
these names) and the torch-free runtime (:mod:`uadlib.runtime.preprocess`) run literally this code,
so an exported detector sees the pixels it was validated on. numpy and OpenCV only.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

PAD_VALUE = 114  # grey padding, the convention of YOLO training


def resize_long_side(img: np.ndarray, size: int, augment: bool = False) -> tuple[np.ndarray, tuple[float, float]]:
    """Resize so the longer side equals ``size``; returns ``(img, (gain_h, gain_w))``.

    Shrinking uses area interpolation (no aliasing) for evaluation and linear interpolation when
    augmenting (faster, and the aliasing is a harmless augmentation of its own).
    """
    h0, w0 = img.shape[:2]
    r = size / max(h0, w0)
    if r == 1:
        return img, (1.0, 1.0)
    w, h = min(size, max(1, round(w0 * r))), min(size, max(1, round(h0 * r)))
    interp = cv2.INTER_LINEAR if (augment or r > 1) else cv2.INTER_AREA
    return cv2.resize(img, (w, h), interpolation=interp), (h / h0, w / w0)


def letterbox(
    img: np.ndarray,
    new_shape: int | tuple[int, int] = 640,
    scaleup: bool = True,
    center: bool = True,
    pad_value: int = PAD_VALUE,
) -> tuple[np.ndarray, tuple[float, float], tuple[float, float]]:
    """Resize ``img`` to fit ``new_shape`` (h, w) keeping its aspect ratio, then pad.

    Returns:
        ``(img, (gain_h, gain_w), (pad_left, pad_top))``: a point ``(x, y)`` of the input maps to
        ``(x * gain_w + pad_left, y * gain_h + pad_top)`` in the output. The gains are per axis
        because the resized size is rounded to whole pixels.
    """
    if isinstance(new_shape, int):
        new_shape = (new_shape, new_shape)
    h0, w0 = img.shape[:2]
    r = min(new_shape[0] / h0, new_shape[1] / w0)
    if not scaleup:
        r = min(r, 1.0)
    w, h = min(new_shape[1], round(w0 * r)), min(new_shape[0], round(h0 * r))
    if (w, h) != (w0, h0):
        img = cv2.resize(img, (w, h), interpolation=cv2.INTER_LINEAR)
    dw, dh = new_shape[1] - w, new_shape[0] - h
    left, top = (dw // 2, dh // 2) if center else (0, 0)
    right, bottom = dw - left, dh - top
    if dw or dh:
        img = cv2.copyMakeBorder(img, top, bottom, left, right, cv2.BORDER_CONSTANT, value=(pad_value,) * 3)
    return img, (h / h0, w / w0), (float(left), float(top))


def rect_shapes(hw: np.ndarray, imgsz: int, batch_size: int, stride: int = 32, pad: float = 0.5) -> np.ndarray:
    """Per-batch letterbox shapes (h, w) for rectangular evaluation of aspect-sorted images.

    Each batch takes the shape that fits its most extreme aspect ratio at long side ``imgsz``,
    rounded up to a multiple of ``stride`` after adding ``pad`` strides of margin.
    """
    aspect = hw[:, 0] / hw[:, 1]  # h / w
    n_batches = math.ceil(len(aspect) / batch_size)
    shapes = np.ones((n_batches, 2))
    for b in range(n_batches):
        ar = aspect[b * batch_size : (b + 1) * batch_size]
        lo, hi = ar.min(), ar.max()
        if hi < 1:  # all landscape: height shrinks
            shapes[b] = (hi, 1)
        elif lo > 1:  # all portrait: width shrinks
            shapes[b] = (1, 1 / lo)
    return (np.ceil(shapes * imgsz / stride + pad).astype(int) * stride).astype(int)


def round_to_stride(imgsz: int, stride: int, what: str = "imgsz") -> tuple[int, str | None]:
    """``imgsz`` rounded up to a multiple of the model's largest ``stride``, and a note when it changed.

    A size that is not a multiple makes the neck's upsampled maps one cell off the backbone's (the
    concatenation fails); the YOLO tools round it up, and so does uadlib, in training, validation,
    export and prediction alike.
    """
    stride = max(1, int(stride))
    rounded = -(-int(imgsz) // stride) * stride
    if rounded == imgsz:
        return int(imgsz), None
    return rounded, f"{what} {imgsz} is not a multiple of the model's largest stride {stride}; using {rounded}"
