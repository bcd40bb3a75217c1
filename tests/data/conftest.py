"""Fixtures for the data tests: tiny image + label folders written on the fly."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

BG = 114  # grey background, the same as the letterbox padding so padding adds no edges
COLOURS = [(0, 0, 255), (0, 255, 0), (255, 0, 0), (0, 255, 255), (255, 0, 255), (255, 255, 0)]


def _write(root: Path, split: str, stem: str, img: np.ndarray, lines: list[str] | None) -> Path:
    (root / "images" / split).mkdir(parents=True, exist_ok=True)
    (root / "labels" / split).mkdir(parents=True, exist_ok=True)
    path = root / "images" / split / f"{stem}.png"
    cv2.imwrite(str(path), img)
    if lines is not None:
        (root / "labels" / split / f"{stem}.txt").write_text("".join(line + "\n" for line in lines))
    return path


@pytest.fixture
def rect_dataset(tmp_path):
    """Factory: images with one filled axis-aligned rectangle each (class k, colour COLOURS[k]).

    ``make(boxes, shape)`` takes pixel boxes ``(x1, y1, x2, y2)`` in edge coordinates and writes
    one image per box; returns the list of image paths.
    """

    def make(boxes, shape=(96, 128), split="train", root=None):
        root = Path(root or tmp_path / "ds")
        h, w = shape
        paths = []
        for k, (x1, y1, x2, y2) in enumerate(boxes):
            img = np.full((h, w, 3), BG, np.uint8)
            img[y1:y2, x1:x2] = COLOURS[k % len(COLOURS)]
            xywh = ((x1 + x2) / 2 / w, (y1 + y2) / 2 / h, (x2 - x1) / w, (y2 - y1) / h)
            line = f"{k % len(COLOURS)} " + " ".join(f"{v:.6f}" for v in xywh)
            paths.append(_write(root, split, f"im{k}", img, [line]))
        return paths

    return make


@pytest.fixture
def obb_dataset(tmp_path):
    """Factory: images with one filled rotated rectangle each; ``make(xywhr_list, shape)`` in pixels."""

    def make(rects, shape=(128, 128), split="train"):
        root = tmp_path / "obb"
        h, w = shape
        paths = []
        for k, (cx, cy, rw, rh, r) in enumerate(rects):
            c, s = np.cos(r), np.sin(r)
            corners = np.array(
                [
                    [cx + sw * rw / 2 * c - sh * rh / 2 * s, cy + sw * rw / 2 * s + sh * rh / 2 * c]
                    for sw, sh in ((1, 1), (-1, 1), (-1, -1), (1, -1))
                ]
            )
            img = np.full((h, w, 3), BG, np.uint8)
            # fillPoly fills pixels whose centres lie inside; centres sit at +0.5 in edge coordinates
            pts = np.round((corners - 0.5) * 16).astype(np.int32)
            cv2.fillPoly(img, [pts], COLOURS[k % len(COLOURS)], cv2.LINE_8, 4)
            norm = (corners / [w, h]).ravel()
            line = f"{k % len(COLOURS)} " + " ".join(f"{v:.6f}" for v in norm)
            paths.append(_write(root, split, f"im{k}", img, [line]))
        return paths

    return make


def colour_mask(img_rgb_chw, k: int) -> np.ndarray:
    """Pixels of a CHW RGB uint8 tensor close to COLOURS[k] (given as BGR)."""
    img = img_rgb_chw.numpy().transpose(1, 2, 0)[..., ::-1].astype(np.int32)
    # half way between the colour and the grey background: edge pixels count when mostly covered
    return np.abs(img - np.array(COLOURS[k])).sum(-1) < 185


@pytest.fixture
def mask_of():
    return colour_mask
