"""Images in, as the detector wants them: H x W x 3 uint8 BGR (OpenCV's order), whatever came in.

Accepted and converted: H x W and H x W x 1 grayscale (to BGR), H x W x 4 BGRA (alpha dropped),
uint16 (scaled to 8 bits: 65535 -> 255), other integer types whose values lie in 0..255.
Refused with :class:`RuntimeInputError`: non-arrays, empty arrays, float images (0..1 or 0..255
cannot be told apart; convert them yourself, e.g. ``(img * 255).round().astype(np.uint8)``),
booleans, integers outside 0..255 other than uint16, and other channel counts.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from uadlib.runtime.errors import RuntimeInputError

IMAGE_SUFFIXES = (
    ".bmp",
    ".dib",
    ".jpeg",
    ".jpg",
    ".jpe",
    ".jp2",
    ".png",
    ".webp",
    ".pbm",
    ".pgm",
    ".ppm",
    ".pxm",
    ".pnm",
    ".sr",
    ".ras",
    ".tiff",
    ".tif",
    ".exr",
    ".hdr",
    ".pic",
)


def _to_uint8(img: np.ndarray, what: str) -> np.ndarray:
    if img.dtype == np.uint8:
        return img
    if img.dtype == np.uint16:
        return np.round(img / 257.0).astype(np.uint8)  # 65535 / 257 = 255 exactly
    if img.dtype == np.bool_ or not np.issubdtype(img.dtype, np.integer):
        kind = "float" if np.issubdtype(img.dtype, np.floating) else str(img.dtype)
        raise RuntimeInputError(
            f"{what}: {kind} images are not accepted ({img.dtype}); convert to uint8 first, "
            f"e.g. (img * 255).round().astype(np.uint8) for values in 0..1"
        )
    lo, hi = int(img.min()), int(img.max())
    if lo < 0 or hi > 255:
        raise RuntimeInputError(
            f"{what}: {img.dtype} values span {lo}..{hi}, outside 0..255; pass uint8 (or uint16, which is scaled)"
        )
    return img.astype(np.uint8)


def as_bgr8(img, what: str = "image") -> np.ndarray:
    """``img`` as a C-contiguous H x W x 3 uint8 BGR array (a copy only where a conversion needs one)."""
    if not isinstance(img, np.ndarray):
        raise RuntimeInputError(f"{what}: expected an H x W x 3 uint8 BGR numpy array, got {type(img).__name__}")
    if img.size == 0:
        raise RuntimeInputError(f"{what}: empty array of shape {img.shape}")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    if img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] not in (3, 4)):
        raise RuntimeInputError(
            f"{what}: expected H x W (gray), H x W x 3 (BGR) or H x W x 4 (BGRA), got shape {img.shape}"
        )
    img = np.ascontiguousarray(_to_uint8(img, what))
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img


def is_image_file(path: str | os.PathLike) -> bool:
    return Path(path).suffix.lower() in IMAGE_SUFFIXES
