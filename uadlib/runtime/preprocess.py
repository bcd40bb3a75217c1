"""Letterbox, colour and layout: a BGR image -> the model's (N, 3, H, W) float32 input, and back.

The resize and padding are :mod:`uadlib.core.letterbox`, called the way the evaluation dataset
calls them (resize the long side with area interpolation when shrinking, then pad centred with
grey 114 without upscaling again), so a square model sees exactly the pixels ``uad-val`` fed it.
Colour goes BGR -> RGB and values are divided by 255 in float32, also as in validation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uadlib.core.letterbox import letterbox, resize_long_side


@dataclass(frozen=True)
class LetterboxMap:
    """Where an original image went in the model input: ``x_in = x * gain_w + pad_left`` (y alike)."""

    orig_shape: tuple[int, int]  # (h0, w0) of the original image
    gain: tuple[float, float]  # (gain_h, gain_w)
    pad: tuple[float, float]  # (pad_left, pad_top)


def letterbox_to(img: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, LetterboxMap]:
    """Fit ``img`` (H x W x 3) into ``shape`` (h, w) keeping its aspect ratio; pad the rest grey.

    For a square ``shape`` this is the evaluation dataset's ``resize_long_side`` + ``letterbox``
    step by step. For a rectangle the long side is first resized to the length at which the
    image fits, so the image is resized once.
    """
    h, w = shape
    h0, w0 = img.shape[:2]
    long_side = h if h == w else min(max(h, w), round(max(h0, w0) * min(h / h0, w / w0)))
    resized, _ = resize_long_side(img, max(1, long_side), augment=False)
    out, (gh, gw), (left, top) = letterbox(resized, (h, w), scaleup=False)
    h1, w1 = resized.shape[:2]
    # total gain from the original pixels, computed as the dataset computes it
    gain = (float(gh * h1 / h0), float(gw * w1 / w0))
    return out, LetterboxMap((int(h0), int(w0)), gain, (float(left), float(top)))


def to_input(images: list[np.ndarray]) -> np.ndarray:
    """Letterboxed H x W x 3 BGR uint8 images -> (N, 3, H, W) float32 RGB in [0, 1]."""
    batch = np.stack(images)[..., ::-1].transpose(0, 3, 1, 2)
    x = np.ascontiguousarray(batch, dtype=np.float32)
    x /= 255
    return x


def unletterbox_xyxy(boxes: np.ndarray, lb: LetterboxMap, clip: bool = True) -> np.ndarray:
    """(n, 4) xyxy in model-input pixels -> original-image pixels (clipped to the image by default)."""
    (gain_h, gain_w), (pad_x, pad_y) = lb.gain, lb.pad
    out = np.empty_like(boxes)
    out[:, [0, 2]] = (boxes[:, [0, 2]] - pad_x) / gain_w
    out[:, [1, 3]] = (boxes[:, [1, 3]] - pad_y) / gain_h
    if clip:
        h0, w0 = lb.orig_shape
        out[:, [0, 2]] = out[:, [0, 2]].clip(0, w0)
        out[:, [1, 3]] = out[:, [1, 3]].clip(0, h0)
    return out


def unletterbox_xywhr(boxes: np.ndarray, lb: LetterboxMap) -> np.ndarray:
    """(n, 5) cx, cy, w, h, angle in model-input pixels -> original pixels (not clipped).

    The letterbox scales both axes alike up to the rounding of the resized size; the angle is kept.
    """
    (gain_h, gain_w), (pad_x, pad_y) = lb.gain, lb.pad
    out = boxes.copy()
    out[:, 0] = (boxes[:, 0] - pad_x) / gain_w
    out[:, 1] = (boxes[:, 1] - pad_y) / gain_h
    out[:, 2] = boxes[:, 2] / gain_w
    out[:, 3] = boxes[:, 3] / gain_h
    return out


def unletterbox_points(points: np.ndarray, lb: LetterboxMap) -> np.ndarray:
    """(..., 2) x, y points (e.g. polygons) in model-input pixels -> original pixels."""
    (gain_h, gain_w), (pad_x, pad_y) = lb.gain, lb.pad
    return (points - np.array([pad_x, pad_y], points.dtype)) / np.array([gain_w, gain_h], points.dtype)
