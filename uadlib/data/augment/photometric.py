"""Colour-space augmentation and mixup (image content only; boxes unaffected)."""

from __future__ import annotations

import cv2
import numpy as np

_RAMP = np.arange(256, dtype=np.float32)


def augment_hsv(
    img: np.ndarray, rng: np.random.Generator, hgain: float = 0.015, sgain: float = 0.7, vgain: float = 0.4
) -> np.ndarray:
    """Random hue rotation and saturation / value gains, applied through per-channel lookup tables.

    Hue moves by ``U(-hgain, hgain)`` of the full circle (OpenCV stores hue as 0..179);
    saturation and value are multiplied by ``U(1 - g, 1 + g)`` and clipped. Returns a new image.
    """
    if not (hgain or sgain or vgain):
        return img
    dh = rng.uniform(-hgain, hgain) * 180
    gs, gv = rng.uniform(1 - sgain, 1 + sgain), rng.uniform(1 - vgain, 1 + vgain)
    hue, sat, val = cv2.split(cv2.cvtColor(img, cv2.COLOR_BGR2HSV))
    lut_h = np.mod(_RAMP + dh, 180).astype(np.uint8)
    lut_s = np.clip(_RAMP * gs, 0, 255).astype(np.uint8)
    lut_v = np.clip(_RAMP * gv, 0, 255).astype(np.uint8)
    hsv = cv2.merge((cv2.LUT(hue, lut_h), cv2.LUT(sat, lut_s), cv2.LUT(val, lut_v)))
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)


def mixup_images(img1: np.ndarray, img2: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Blend two same-size images with a ratio drawn from Beta(32, 32) (close to 0.5)."""
    r = rng.beta(32.0, 32.0)
    return cv2.addWeighted(img1, r, img2, 1 - r, 0.0)


def flip_lr(img: np.ndarray, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mirror left-right; x -> W - x for every corner (edge coordinates)."""
    corners = corners.copy()
    corners[..., 0] = img.shape[1] - corners[..., 0]
    return np.ascontiguousarray(img[:, ::-1]), corners


def flip_ud(img: np.ndarray, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mirror up-down; y -> H - y for every corner."""
    corners = corners.copy()
    corners[..., 1] = img.shape[0] - corners[..., 1]
    return np.ascontiguousarray(img[::-1]), corners
