"""UAD-like obstacle scenes: what a low-flying UAV's forward camera sees (paper 000, Section 4.1).

Poles, trees, cars and persons stand on a ground plane seen in perspective, so far objects are
small and crowd the horizon, near ones are large and cut by the image border, and nearer objects
occlude farther ones (objects are drawn far to near). Labels are the tight boxes of the visible
pixels of each object, taken from an instance id map drawn alongside the image, after every
geometric step (camera roll and shake) has been applied to both. Objects that are mostly hidden
are not labelled, as an annotator could not box them either.
"""

from __future__ import annotations

import cv2
import numpy as np

from .common import Painter, finish, instance_boxes, motion_blur, value_noise
from .uad_background import Camera, draw_background
from .uad_objects import CLASS_FREQ, CLASS_NAMES, DRAWERS, Style

UAD_NAMES = list(CLASS_NAMES)
MIN_VISIBLE = 0.35  # fraction of an object's pixels that must stay visible for it to be labelled
# rough footprint widths (m) of each class, for the contact shadow
_SHADOW_W = (0.8, 2.0, 4.5, 0.6)


def _hw(imgsz: int | tuple[int, int]) -> tuple[int, int]:
    h, w = (imgsz, imgsz) if isinstance(imgsz, (int, np.integer)) else imgsz
    if min(h, w) < 32:
        raise ValueError(f"synthetic scenes need at least 32 px per side, got {h}x{w}")
    return int(h), int(w)


def _positions(
    rng: np.random.Generator, cam: Camera, cls: np.ndarray, far_bias: float = 2.0, nearest: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Ground rows (far ones more likely) and columns; cars keep to the road, poles line it."""
    n = len(cls)
    rows = np.array([cam.ground_row(u) for u in nearest * rng.random(n) ** far_bias])
    xs = rng.uniform(-0.05, 1.05, n) * cam.w
    if cam.road is not None:
        vx, half, tilt = cam.road
        hy = max(cam.horizon, -cam.h)
        t = np.clip((rows - hy) / (cam.h * 1.05 - hy), 0, 1)
        centre, half_w = vx + tilt * t, half * t
        on_road = (cls == 2) & (rng.random(n) < 0.7)
        xs = np.where(on_road, centre + rng.uniform(-0.8, 0.8, n) * half_w, xs)
        side = np.where(rng.random(n) < 0.5, -1.0, 1.0)
        roadside = (cls == 0) & (rng.random(n) < 0.5)
        xs = np.where(roadside, centre + side * half_w * rng.uniform(1.05, 1.4, n), xs)
    return rows, xs


def _light_and_camera(rng: np.random.Generator, img: np.ndarray, idmap: np.ndarray, tex: np.ndarray):
    """Exposure and colour cast, camera roll and shake, blur, object surface texture and noise."""
    gain, gamma = rng.uniform(0.6, 1.3), rng.uniform(0.7, 1.4)
    ramp = np.arange(256, dtype=np.float32) / 255
    luts = [np.clip(255 * (ramp**gamma) * gain * rng.uniform(0.85, 1.15), 0, 255).astype(np.uint8) for _ in range(3)]
    img = cv2.merge([cv2.LUT(c, lut) for c, lut in zip(cv2.split(img), luts)])
    h, w = idmap.shape
    if rng.random() < 0.5:  # UAV roll and shake: rotate about a point near the centre, zoomed to fill
        m = cv2.getRotationMatrix2D(
            (w / 2 + rng.uniform(-0.05, 0.05) * w, h / 2 + rng.uniform(-0.05, 0.05) * h), rng.uniform(-8, 8), 1.16
        )
        img = cv2.warpAffine(img, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
        idmap = cv2.warpAffine(idmap, m, (w, h), flags=cv2.INTER_NEAREST, borderValue=0)
    if rng.random() < 0.3:
        length = int(rng.integers(3, 4 + 6 * w // 320)) | 1
        img = motion_blur(img, length, rng.uniform(-30, 30) if rng.random() < 0.7 else rng.uniform(0, 180))
    elif rng.random() < 0.12:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.7, 1.4))
    # surface texture on every object pixel, so flat fills do not give objects away
    surface = np.where(idmap > 0, 0.85 + 0.3 * tex, 1.0).astype(np.float32)
    return finish(img, rng, rng.uniform(0, 6), surface), idmap


def uad_scene(
    rng: np.random.Generator,
    imgsz: int | tuple[int, int] = 320,
    merge_classes: bool = False,
    max_objects: int = 24,
    min_objects: int = 2,
    far_bias: float = 2.0,
    nearest: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """One UAV-view obstacle scene.

    Args:
        rng: the random generator (the scene is a pure function of its state).
        imgsz: side length, or ``(h, w)``.
        merge_classes: label every obstacle as class 0 (``obstacle``), as paper 000 trains.
        max_objects, min_objects: range of objects placed (some end up hidden or off-image).
        far_bias: objects stand at depth fraction ``nearest * u ** far_bias`` (u uniform): larger is farther.
        nearest: the nearest depth fraction an object may stand at (1: the bottom of the image); with
            ``nearest=0.25, far_bias=1.2`` most objects are under 32 px (the small-object set).

    Returns:
        ``(image, labels)``: BGR uint8 ``(h, w, 3)`` and float32 ``(n, 5)`` rows ``cls cx cy w h``
        normalised to the image; classes 0 pole, 1 tree, 2 car, 3 person.
    """
    h, w = _hw(imgsz)
    if not (far_bias > 0 and 0 < nearest <= 1):
        raise ValueError(f"need far_bias > 0 and 0 < nearest <= 1, got far_bias={far_bias}, nearest={nearest}")
    if not 0 <= min_objects <= max_objects <= 254:
        raise ValueError(f"need 0 <= min_objects <= max_objects <= 254, got {min_objects}, {max_objects}")
    img, cam = draw_background(rng, h, w)
    idmap = np.zeros((h, w), np.uint8)
    p = Painter(img, idmap)
    n = int(rng.integers(min_objects, max_objects + 1))
    cls = rng.choice(4, n, p=CLASS_FREQ)
    rows, xs = _positions(rng, cam, cls, far_bias, nearest)
    order = np.argsort(rows, kind="stable")  # far to near: the painter's algorithm does occlusion
    sun_side = 1.0 if rng.random() < 0.5 else -1.0
    scene_light = rng.uniform(0.8, 1.15)
    full = np.zeros(n, np.int64)
    for k, j in enumerate(order, start=1):
        m = cam.metres_to_px(rows[j])
        st = Style(scene_light * rng.uniform(0.55, 1.25), sun_side, cam.haze, cam.haze_at(rows[j]))
        sw = _SHADOW_W[cls[j]] * m
        p.shade_ellipse((xs[j] + sun_side * 0.2 * sw, rows[j]), (sw * 0.6, max(1.0, sw * 0.08)), 0.55)
        DRAWERS[cls[j]](p, rng, k, xs[j], rows[j], m, st)
        full[k - 1] = np.count_nonzero(idmap == k)  # on top of everything so far: its full area
    tex = value_noise(rng, (h, w), cell=2.5 * w / 320, octaves=2)
    img, idmap = _light_and_camera(rng, img, idmap, tex)
    boxes, counts = instance_boxes(idmap, n)
    bw, bh = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    keep = (counts >= 6) & (counts >= MIN_VISIBLE * np.maximum(full, 1)) & (bw >= 2) & (bh >= 3)
    labels_cls = np.zeros(n) if merge_classes else cls[order].astype(np.float64)
    b = boxes[keep].astype(np.float64)
    xywh = np.stack(
        ((b[:, 0] + b[:, 2]) / 2 / w, (b[:, 1] + b[:, 3]) / 2 / h, (b[:, 2] - b[:, 0]) / w, (b[:, 3] - b[:, 1]) / h), 1
    )
    labels = np.concatenate((labels_cls[keep, None], xywh), 1).astype(np.float32)
    return img, labels
