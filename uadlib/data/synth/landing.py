"""Top-down landing scenes with oriented boxes (paper 004, Section 4.2).

A downward-looking camera over roads and parking areas sees vehicles at arbitrary headings; one
of them, the moving landing platform, carries a 1 m board with the 0.5 m landing pattern. Classes:
0 ``vehicle`` (every vehicle, the platform included) and 1 ``mark`` (the pattern). As in the
paper's data, some scenes show the board on the ground, some no target at all, and some carry
decoy boards with wrong patterns (unlabelled); light ranges from strong sun to night, with glare
that can wash out the mark. The pixels-per-metre scale spans a range of flight heights, so at
the top of it the mark is only a few pixels wide (it is labelled from 3 px per side).
"""

from __future__ import annotations

import cv2
import numpy as np

from uadlib.core.boxes import xywhr2corners

from .common import Painter, finish, motion_blur, random_colour, scaled
from .landing_parts import clutter, draw_board, draw_vehicle, ground, place, road

LANDING_NAMES = ["vehicle", "mark"]
# (min length, max length, min width, max width) in metres of car, pickup, van / truck
_SIZES = ((3.8, 4.9, 1.7, 1.9), (5.0, 5.6, 1.85, 2.0), (5.0, 7.0, 1.9, 2.3))
_BOARD_X = (-0.15, -0.5, -0.3)  # where the board sits along each kind (fraction of half length)
MIN_MARK_PX = 3.0


def _hw(imgsz) -> tuple[int, int]:
    h, w = (imgsz, imgsz) if isinstance(imgsz, (int, np.integer)) else imgsz
    if min(h, w) < 32:
        raise ValueError(f"synthetic scenes need at least 32 px per side, got {h}x{w}")
    return int(h), int(w)


def _overlaps(cand: np.ndarray, placed: list[np.ndarray]) -> bool:
    """Separating-axis test of one quadrilateral (4, 2) against placed ones, vectorised."""
    if not placed:
        return False
    others = np.stack(placed)  # (k, 4, 2)
    quads = np.concatenate((np.broadcast_to(cand, others.shape)[:, None], others[:, None]), 1)  # (k, 2, 4, 2)
    edges = np.roll(quads, -1, axis=2) - quads
    axes = np.stack((-edges[..., 1], edges[..., 0]), -1).reshape(len(others), 8, 2)  # edge normals
    proj_a = np.einsum("kad,pd->kap", axes, cand)  # (k, 8 axes, 4 points)
    proj_b = np.einsum("kad,kpd->kap", axes, others)
    separated = (proj_a.max(-1) < proj_b.min(-1)) | (proj_b.max(-1) < proj_a.min(-1))
    return bool((~separated.any(-1)).any())


def _place_vehicle(rng, h, w, m, length, width, road_info, placed):
    """Pick a pose fully inside the image that overlaps no placed vehicle; None if none is found."""
    half_diag = 0.5 * np.hypot(length, width) * m
    if 2 * half_diag >= min(h, w):
        return None
    for _ in range(25):
        if road_info is not None and rng.random() < 0.7:  # in a lane of the road
            rx, ry, heading, rw = road_info
            t, lane = rng.uniform(-1, 1) * max(h, w), rng.choice([-0.25, 0.25]) * rw * m
            c, s = np.cos(heading), np.sin(heading)
            cx, cy = rx + t * c - lane * s, ry + t * s + lane * c
            heading = heading + (np.pi if rng.random() < 0.5 else 0.0) + rng.normal(0, 0.03)
        else:
            cx, cy, heading = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(0, 2 * np.pi)
        if not (half_diag <= cx <= w - half_diag and half_diag <= cy <= h - half_diag):
            continue
        corners = xywhr2corners(np.array([[cx, cy, (length + 0.6) * m, (width + 0.6) * m, heading]]))[0]
        if not _overlaps(corners, placed):
            placed.append(corners)
            return cx, cy, heading
    return None


def _light_mode(rng) -> tuple[int, float, float, float]:
    """Strong sun (0), weak sun (1) or night (2): (mode, gain, noise sigma, shadow brightness)."""
    mode = int(rng.choice(3, p=[0.5, 0.3, 0.2]))
    if mode == 0:
        return mode, rng.uniform(0.95, 1.25), rng.uniform(0, 4), rng.uniform(0.4, 0.6)
    if mode == 1:
        return mode, rng.uniform(0.65, 0.95), rng.uniform(1, 5), rng.uniform(0.7, 0.85)
    return mode, rng.uniform(0.2, 0.45), rng.uniform(4, 9), 0.9


def _gain_map(rng, h: int, w: int, mode: int, gain: float, hot_spots) -> np.ndarray:
    """Per-pixel light: the global gain, street-lamp glows at night, sun glare on the board."""
    gmap = np.full((h, w), gain, np.float32)
    if mode != 2 and not hot_spots:
        return gmap
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    if mode == 2:
        for _ in range(rng.integers(1, 4)):
            x0, y0, r = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(0.15, 0.5) * max(h, w)
            gmap += rng.uniform(0.5, 1.5) * np.exp(-((xx - x0) ** 2 + (yy - y0) ** 2) / (2 * r * r))
    for x0, y0, r in hot_spots:  # glare strong enough to wash the small mark out
        gmap *= 1 + rng.uniform(0.8, 2.0) * np.exp(-((xx - x0) ** 2 + (yy - y0) ** 2) / (2 * r * r))
    return gmap


def _vehicles(rng, p: Painter, hw, m: float, road_info, n: int, has_platform: bool, sun, shadow: float, placed):
    """Place and draw ``n`` vehicles (the first is the platform when ``has_platform``).

    Returns the vehicle boxes ``(cls, cx, cy, w, h, angle)`` in pixels and the board pose
    ``(x, y, angle)`` on the platform, or None.
    """
    h, w = hw
    poses = []
    for k in range(n):
        kind = int(rng.choice(3, p=[0.6, 0.25, 0.15])) if k or not has_platform else int(rng.integers(3))
        lo_l, hi_l, lo_w, hi_w = _SIZES[kind]
        length, width = rng.uniform(lo_l, hi_l), rng.uniform(lo_w, hi_w)
        pose = _place_vehicle(rng, h, w, m, length, width, road_info, placed)
        if pose is not None:
            poses.append((k == 0 and has_platform, kind, length, width, pose))
    boxes, mark = [], None
    for is_platform, kind, length, width, (cx, cy, heading) in poses:
        draw_vehicle(rng, p, cx, cy, heading, m, length, width, kind, sun, shadow)
        boxes.append((0, cx, cy, length * m, width * m, heading))
        if is_platform:
            bx, by = place([(_BOARD_X[kind] * length / 2, 0.0)], cx, cy, heading, m)[0]
            mark = (bx, by, heading + rng.normal(0, 0.08))
    return boxes, mark


def landing_scene(
    rng: np.random.Generator,
    imgsz: int | tuple[int, int] = 320,
    max_vehicles: int = 8,
    p_platform: float = 0.8,
    p_ground_board: float = 0.08,
    p_decoy: float = 0.35,
) -> tuple[np.ndarray, np.ndarray]:
    """One top-down landing scene.

    Args:
        rng: the random generator (the scene is a pure function of its state).
        imgsz: side length or ``(h, w)``.
        max_vehicles: other vehicles besides the platform (0..max, as many as fit).
        p_platform: probability of the platform vehicle with the mark; ``p_ground_board``: of the
            board lying on the ground instead; otherwise there is no mark.
        p_decoy: probability of one or two boards with wrong patterns.

    Returns:
        ``(image, labels)``: BGR uint8 and float32 ``(n, 9)`` rows ``cls x1 y1 x2 y2 x3 y3 x4 y4``
        normalised, corners in order around the box, all inside the image.
    """
    h, w = _hw(imgsz)
    m = rng.uniform(8, 32) * min(h, w) / 320  # pixels per metre: the flight height
    img = np.clip(ground(rng, h, w, m), 0, 255).astype(np.uint8)
    p = Painter(img, np.zeros((1, 1), np.uint8))
    road_info = road(rng, p, h, w, m) if rng.random() < 0.6 else None
    clutter(rng, p, h, w, m)
    ang = rng.uniform(0, 2 * np.pi)
    sun = rng.uniform(0.2, 1.2) * np.array([np.cos(ang), np.sin(ang)])
    mode, gain, sigma, shadow = _light_mode(rng)
    hot_spots: list[tuple[float, float, float]] = []
    placed: list[np.ndarray] = []  # the (4, 2) corners of every vehicle and board placed so far
    ink = scaled(random_colour(rng, (0.0, 0.3), (0.02, 0.25)), 1.0)
    paper = scaled(random_colour(rng, (0.0, 0.12), (0.75, 1.0)), 1.0)
    scenario = rng.random()
    has_platform = scenario < p_platform
    n_vehicles = int(rng.integers(0, max_vehicles + 1)) + int(has_platform)
    boxes, mark = _vehicles(rng, p, (h, w), m, road_info, n_vehicles, has_platform, sun, shadow, placed)
    if mark is None and not has_platform and scenario < p_platform + p_ground_board:
        pose = _place_vehicle(rng, h, w, m, 1.0, 1.0, None, placed)
        if pose is not None:
            mark = pose
    if mark is not None:
        bx, by, heading = mark
        draw_board(rng, p, bx, by, heading, m, 0, ink, paper)
        if 0.5 * m >= MIN_MARK_PX:
            boxes.append((1, mark[0], mark[1], 0.5 * m, 0.5 * m, mark[2]))
        if rng.random() < 0.12:
            hot_spots.append((mark[0], mark[1], rng.uniform(0.3, 0.8) * m))
    if rng.random() < p_decoy:
        for _ in range(int(rng.integers(1, 3))):
            pose = _place_vehicle(rng, h, w, m, 1.0, 1.0, None, placed)
            if pose is not None:
                bx, by, heading = pose
                draw_board(rng, p, bx, by, heading, m, int(rng.integers(1, 5)), ink, paper)
    if rng.random() < 0.3:  # platform or UAV motion
        img = motion_blur(img, int(rng.integers(3, 4 + 4 * w // 320)) | 1, rng.uniform(0, 180))
    elif rng.random() < 0.1:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.6, 1.2))
    img = finish(img, rng, sigma, _gain_map(rng, h, w, mode, gain, hot_spots))
    if not boxes:
        return img, np.zeros((0, 9), np.float32)
    arr = np.array(boxes, np.float64)
    corners = xywhr2corners(arr[:, 1:]).astype(np.float64) / np.array([w, h])
    return img, np.concatenate((arr[:, :1], corners.reshape(-1, 8)), 1).astype(np.float32)
