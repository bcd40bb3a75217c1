"""Drone-detector images from the pursuit world (:mod:`uadlib.worlds.pursuit.world`), one class ``drone``.

Each image is one instant of a random pursuit sequence (a random world seed and a random frame of
its scripted follower), either the whole frame at the dataset size (what a full-frame detector sees
of a 640x480 frame resized: far targets are a few pixels) or, with probability ``crop_fraction``, a
crop around the target resized to the dataset size (what a detector sees behind a search-area
proposal: a window of the 640x480 frame 1.5-6 times the target's size, at least 48 px wide, the
target anywhere inside it, upsampled, so a far target becomes large). Crops keep the frame's 4:3
aspect ratio; they are rendered as the view of a camera turned towards the window's centre at the
frame's focal length and resolution (the window's pixels but for the slight keystone of an off-axis
window), which costs in proportion to the window's area. Labels are the target's tight box from the
renderer (dropped when under a pixel at the dataset size); frames where the target is out of view
are kept with empty labels (negatives).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np

from uadlib.worlds.pursuit.world import PursuitWorld

from .flight import flight_hw
from .writer import _write_dataset

PURSUIT_NAMES = ["drone"]
SOURCE_SIZE = (640, 480)  # (width, height) of the rendered frames, as in the pursuit sequences
MAX_FRAME = 450  # instants are drawn from the first 15 s of a sequence
MIN_CROP = 48.0


def _crop_window(rng: np.random.Generator, box: np.ndarray, frame_wh: tuple[int, int], aspect: float):
    """A crop ``(x0, y0, width, height)`` (frame pixels, float) holding ``box`` whole when it can."""
    fw, fh = frame_wh
    bw, bh = float(box[2] - box[0]), float(box[3] - box[1])
    size = max(bw, bh * aspect) * rng.uniform(1.5, 6.0)
    cw = float(np.clip(size, MIN_CROP, fw))
    ch = min(cw / aspect, float(fh))
    cw = ch * aspect
    # the target anywhere inside the crop: its left edge uniform in the room the crop leaves
    x0 = box[0] - rng.uniform(0, max(cw - bw, 0.0))
    y0 = box[1] - rng.uniform(0, max(ch - bh, 0.0))
    x0 = float(np.clip(x0, 0, fw - cw))
    y0 = float(np.clip(y0, 0, fh - ch))
    return x0, y0, cw, ch


def pursuit_scene(
    rng: np.random.Generator,
    imgsz: int | tuple[int, int] = 320,
    crop_fraction: float = 0.5,
    source_size: tuple[int, int] | list[int] = SOURCE_SIZE,
) -> tuple[np.ndarray, np.ndarray]:
    """One detector image: ``(image (h, w, 3) uint8 BGR, labels (n, 5) float32 cls cx cy w h normalised)``.

    ``imgsz`` is the width of a 4:3 image or ``(h, w)``. A full frame is rendered at that size directly
    (the same field of view as the ``source_size`` frame, so the same as resizing it); a crop is a window
    of the ``source_size`` (width, height) frame, rendered at that frame's resolution by
    :meth:`PursuitWorld.render_pointed` and resized.
    """
    if not 0 <= crop_fraction <= 1:
        raise ValueError(f"pursuit scenes: crop_fraction must lie in [0, 1], got {crop_fraction}")
    h, w = flight_hw(imgsz)
    src = (int(source_size[0]), int(source_size[1]))
    seed, frame, draw = int(rng.integers(2**31)), int(rng.integers(MAX_FRAME)), rng.random()
    source = PursuitWorld(seed, src, follower="scripted")
    source.seek(frame)
    source_box = source.target_box()
    if source_box is not None and draw < crop_fraction:
        x0, y0, cw, ch = _crop_window(rng, source_box, src, w / h)
        size = (max(8, int(round(cw))), max(8, int(round(ch))))
        view, box = source.render_pointed(x0 + cw / 2, y0 + ch / 2, size)
        shrink = size[0] > w
        img = cv2.resize(view, (w, h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
        sx, sy = w / size[0], h / size[1]
    else:
        world = PursuitWorld(seed, (w, h), follower="scripted")
        world.seek(frame)
        img, box, sx, sy = world.render(), world.target_box(), 1.0, 1.0
    return img, _label(box, sx, sy, w, h)


def _label(box: np.ndarray | None, sx: float, sy: float, w: int, h: int) -> np.ndarray:
    """The YOLO row of a box scaled by ``(sx, sy)`` and clipped to the image; none when under a pixel."""
    if box is None:
        return np.zeros((0, 5), np.float32)
    b = np.clip(np.array([box[0] * sx, box[1] * sy, box[2] * sx, box[3] * sy]), 0, [w, h, w, h])
    if b[2] - b[0] < 1 or b[3] - b[1] < 1:
        return np.zeros((0, 5), np.float32)
    xywh = [(b[0] + b[2]) / 2 / w, (b[1] + b[3]) / 2 / h, (b[2] - b[0]) / w, (b[3] - b[1]) / h]
    return np.array([[0.0, *xywh]], np.float32)


def make_pursuit_dataset(
    root: str | Path,
    n_train: int = 400,
    n_val: int = 100,
    imgsz: int | tuple[int, int] | list[int] = 320,
    seed: int = 0,
    n_test: int = 0,
    crop_fraction: float = 0.5,
    source_size: tuple[int, int] | list[int] = SOURCE_SIZE,
) -> Path:
    """Write the pursuit world's drone dataset (one class ``drone``) as images / labels / data.yaml at ``root``.

    ``imgsz`` is the width of a 4:3 image or ``(h, w)``; ``crop_fraction`` is the share of images that
    are crops around the target; ``source_size`` is the (width, height) the frames are rendered at.
    Returns the dataset YAML's path.
    """
    size = imgsz if isinstance(imgsz, int) else [int(v) for v in imgsz]
    src = [int(v) for v in source_size]
    spec: dict[str, Any] = {
        "kind": "pursuit",
        "n_train": n_train,
        "n_val": n_val,
        "n_test": n_test,
        "imgsz": size,
        "seed": seed,
        "crop_fraction": crop_fraction,
        "source_size": src,
    }
    shape = size if isinstance(size, int) else (size[0], size[1])

    def scene(rng):
        return pursuit_scene(rng, shape, crop_fraction, src)

    return _write_dataset(
        Path(root), list(PURSUIT_NAMES), {"train": n_train, "val": n_val, "test": n_test}, seed, scene, spec
    )
