"""Obstacle scenes rendered by the avoidance simulator's 3-D world (:mod:`uadlib.worlds.obstacles`).

A detector trained on these images sees, in the closed-loop flight, frames from the very same
renderer: the left view of the stereo camera flying past poles, trees, cars and persons (the four
classes of UAD, in the order of :data:`uadlib.data.synth.UAD_NAMES`). Each scene draws a random
camera height (1-3 m), heading, small pitch and roll, 2-10 obstacles 1-15 m ahead, sometimes a wall
among them and buildings far behind (walls are never labelled: the detector does not know them),
a random daylight, and then camera effects (exposure, gamma, colour cast, blur, noise). Labels are
the tight boxes of each obstacle's visible pixels from the renderer's instance map; an obstacle
hidden behind others for more than ``1 - MIN_VISIBLE`` of its area is not labelled.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from uadlib.worlds.obstacles import (
    Obstacle,
    Pose,
    StereoRig,
    instance_boxes,
    random_environment,
    random_obstacles,
    render_view,
    wall,
)

from .common import finish, motion_blur
from .uad import MIN_VISIBLE, UAD_NAMES

FLIGHT_NAMES = list(UAD_NAMES)
_CLASS = {name: i for i, name in enumerate(UAD_NAMES)}
FOCAL_AT_640 = 700.0  # the flight camera's focal length in pixels at 640 px width
LABELLED_KINDS = ("pole", "tree", "person", "car")


def flight_hw(imgsz: int | tuple[int, int] | list[int]) -> tuple[int, int]:
    """``(h, w)`` of a scene: an int is the width of a 4:3 image, a pair is ``(h, w)``."""
    if isinstance(imgsz, (int, np.integer)):
        w = int(imgsz)
        h = int(round(w * 3 / 4))
    else:
        if len(imgsz) != 2:
            raise ValueError(f"flight scenes: imgsz must be a width or (h, w), got {imgsz!r}")
        h, w = int(imgsz[0]), int(imgsz[1])
    if min(h, w) < 32:
        raise ValueError(f"flight scenes need at least 32 px per side, got {h}x{w}")
    return h, w


def _walls(rng: np.random.Generator, pose: Pose, obstacles: list[Obstacle], wall_prob: float) -> list[Obstacle]:
    """Sometimes a wall among the obstacles, sometimes buildings far behind them; none touches an obstacle."""
    out: list[Obstacle] = []
    fwd = np.array([math.sin(pose.yaw), math.cos(pose.yaw)])
    right = np.array([math.cos(pose.yaw), -math.sin(pose.yaw)])
    wanted = []
    if rng.random() < wall_prob:
        wanted.append((rng.uniform(6.0, 22.0), rng.uniform(-5.0, 5.0), rng.uniform(3.0, 20.0), rng.uniform(2.0, 6.0)))
    if rng.random() < 0.5:
        for _ in range(int(rng.integers(1, 4))):
            wanted.append(
                (rng.uniform(30.0, 60.0), rng.uniform(-30.0, 30.0), rng.uniform(8.0, 20.0), rng.uniform(4.0, 12.0))
            )
    for ahead, side, width, height in wanted:
        x, z = np.array([pose.x, pose.z]) + ahead * fwd + side * right
        seed = int(rng.integers(2**31))
        shade = rng.uniform(110, 200)
        colour = tuple(int(np.clip(shade * f, 0, 255)) for f in rng.uniform(0.85, 1.1, 3))
        candidate = wall(
            float(x),
            float(z),
            float(width),
            float(height),
            float(rng.uniform(0.2, 0.4)),
            float(pose.yaw + rng.uniform(-0.5, 0.5)),
            (colour[0], colour[1], colour[2]),
            seed,
        )
        centres = np.array([[o.x, 0.0, o.z] for o in obstacles + out]).reshape(-1, 3)
        margins = np.array([o.footprint_radius for o in obstacles + out]) + 0.3
        clear = candidate.clearance(centres) > margins if len(centres) else np.ones(0, bool)
        if clear.all() and candidate.clearance(pose.centre[None])[0] > 1.0:
            out.append(candidate)
    return out


def _camera_effects(rng: np.random.Generator, img: np.ndarray) -> np.ndarray:
    """Exposure, gamma and colour cast, sometimes a little blur, then sensor noise."""
    gain, gamma = rng.uniform(0.7, 1.25), rng.uniform(0.75, 1.3)
    ramp = np.arange(256, dtype=np.float32) / 255
    luts = [np.clip(255 * (ramp**gamma) * gain * rng.uniform(0.9, 1.1), 0, 255).astype(np.uint8) for _ in range(3)]
    img = cv2.merge([cv2.LUT(c, lut) for c, lut in zip(cv2.split(img), luts)])
    w = img.shape[1]
    blur = rng.random()
    if blur < 0.15:
        length = int(rng.integers(3, 4 + 3 * w // 320)) | 1
        img = motion_blur(img, length, rng.uniform(-30, 30) if rng.random() < 0.7 else rng.uniform(0, 180))
    elif blur < 0.35:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.2))
    return finish(img, rng, rng.uniform(0.5, 4.0))


def flight_scene(
    rng: np.random.Generator,
    imgsz: int | tuple[int, int] = 320,
    merge_classes: bool = False,
    min_objects: int = 2,
    max_objects: int = 10,
    wall_prob: float = 0.3,
) -> tuple[np.ndarray, np.ndarray]:
    """One forward-camera scene of the flight world (the left view of the stereo rig).

    Args:
        rng: the random generator (the scene is a pure function of its state).
        imgsz: image width of a 4:3 image (320 -> 320x240), or ``(h, w)``; the focal length scales
            with the width (700 px at 640).
        merge_classes: label every obstacle as class 0 (``obstacle``), as paper 000 trains.
        min_objects, max_objects: range of obstacles placed (some end up hidden or out of view).
        wall_prob: chance of an (unlabelled) wall among the obstacles.

    Returns:
        ``(image, labels)``: BGR uint8 ``(h, w, 3)`` and float32 ``(n, 5)`` rows ``cls cx cy w h``
        normalised to the image; classes 0 pole, 1 tree, 2 car, 3 person.
    """
    h, w = flight_hw(imgsz)
    if not 0 <= min_objects <= max_objects <= 200:
        raise ValueError(f"need 0 <= min_objects <= max_objects <= 200, got {min_objects}, {max_objects}")
    rig = StereoRig(w, h, FOCAL_AT_640 * w / 640)
    pose = Pose(
        x=float(rng.uniform(-100, 100)),
        z=float(rng.uniform(-100, 100)),
        altitude=float(rng.uniform(1.0, 3.0)),
        yaw=float(rng.uniform(-math.pi, math.pi)),
        pitch=float(np.clip(rng.normal(0.0, 0.04), -0.1, 0.1)),
        roll=float(np.clip(rng.normal(0.0, 0.04), -0.1, 0.1)),
    )
    obstacles = random_obstacles(
        rng, (min_objects, max_objects), (1.0, 15.0), LABELLED_KINDS, pose, float(rng.uniform(3.0, 7.0))
    )
    scene = obstacles + _walls(rng, pose, obstacles, wall_prob)
    view = render_view(scene, rig, pose, "left", random_environment(rng))
    img = _camera_effects(rng, view.image)
    boxes, indices, counts, _ = instance_boxes(view.instance, view.depth, len(scene), min_pixels=6)
    kinds = [scene[i].kind for i in indices]
    bw, bh = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    labelled = np.array([k in _CLASS for k in kinds], bool)
    keep = labelled & (counts >= MIN_VISIBLE * np.maximum(view.full_pixels[indices], 1)) & (bw >= 2) & (bh >= 3)
    cls = np.array([0 if merge_classes else _CLASS[k] for k, ok in zip(kinds, keep) if ok], np.float64)
    b = boxes[keep]
    xywh = np.stack(
        ((b[:, 0] + b[:, 2]) / 2 / w, (b[:, 1] + b[:, 3]) / 2 / h, (b[:, 2] - b[:, 0]) / w, (b[:, 3] - b[:, 1]) / h), 1
    )
    labels = np.concatenate((cls[:, None], xywh), 1).astype(np.float32)
    return img, labels
