"""The target quad-rotor of the pursuit world (:mod:`uadlib.worlds.pursuit.world`): its parts and its
anti-aliased, ray-cast image layer.

The drone is built of the obstacle world's convex primitives (:mod:`uadlib.worlds.obstacles.geometry`),
each in its own frame inside the body frame (x right, y up, z forward, origin at the body centre):
a body box with a canopy, four arms in an X, four motors, four translucent rotor discs (spinning
blades seen at a 1/60 s exposure), optional landing skids and a camera pod. The two front arms
carry a marker colour, so the heading can be read from the picture.

Only the pixels of the drone's projected bounding sphere are traced, each by ``ss x ss`` sub-pixel
rays (more for small images of the drone, so a 5 px target keeps its colours instead of aliasing
to one arm or to nothing); the sub-samples are averaged into a premultiplied colour and a coverage.
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass

import numpy as np

from uadlib.worlds.obstacles.geometry import BOX, CYLINDER, SPHERE, Part, intersect, surface_coordinates

ROTOR_ALPHA = 0.45  # opacity of a spinning rotor disc
_MIN_SUBSAMPLED = 48.0  # the traced window gets at least this many sub-samples along its longer side
_MAX_SS = 8
_NEAR = 0.05  # a drone closer than this (metres, bounding sphere to camera) is not drawn


@dataclass(frozen=True)
class DronePart:
    """One primitive placed in the body frame: ``body = rotation @ local + offset``; rotors are translucent."""

    part: Part
    rotation: np.ndarray
    offset: np.ndarray
    rotor: bool = False


@dataclass(frozen=True)
class DroneModel:
    """A quad-rotor: its parts and the radius of a body-frame sphere around the origin that holds it."""

    parts: tuple[DronePart, ...]
    radius: float
    width: float  # rotor tip to rotor tip across the X, metres


def _yaw_matrix(angle: float) -> np.ndarray:
    """Rotation about the body y axis taking local z (forward) to ``(sin a, 0, cos a)``."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _hsv_bgr(h: float, s: float, v: float) -> tuple[float, float, float]:
    r, g, b = colorsys.hsv_to_rgb(h % 1.0, s, v)
    return (255.0 * b, 255.0 * g, 255.0 * r)


def random_drone(rng: np.random.Generator, width_range: tuple[float, float] = (0.12, 0.38)) -> DroneModel:
    """A quad-rotor of random size (``width_range``, rotor tip to tip) and random colours."""
    width = float(rng.uniform(*width_range))
    prop = float(rng.uniform(0.5, 0.62))  # rotor radius over arm length
    arm = width / (2 * (math.sqrt(0.5) + prop))  # centre to motor axis
    body_col = _hsv_bgr(rng.random(), rng.uniform(0.0, 0.9), rng.uniform(0.25, 0.95))
    dark = rng.random() < 0.5
    arm_col = _hsv_bgr(0.0, 0.0, rng.uniform(0.1, 0.25)) if dark else body_col
    canopy_col = _hsv_bgr(rng.random(), rng.uniform(0.0, 0.8), rng.uniform(0.2, 1.0))
    marker_col = _hsv_bgr(rng.choice([0.0, 0.08, 0.33, 0.6]), 0.9, 0.9)  # red, orange, green or blue front
    motor_col = _hsv_bgr(0.0, 0.0, rng.uniform(0.15, 0.6))
    rotor_col = _hsv_bgr(rng.random(), rng.uniform(0.0, 0.6), rng.choice([0.12, 0.5, 0.9]))
    eye = np.eye(3)
    zero = np.zeros(3)

    def solid(shape: int, params: tuple[float, ...], colour, rotation=eye, offset=zero) -> DronePart:
        return DronePart(Part(shape, params, "paint", colour, colour, (0.0, 0.0)), rotation, np.asarray(offset))

    bx, by, bz = 0.3 * arm * rng.uniform(0.9, 1.2), 0.14 * arm * rng.uniform(0.9, 1.3), 0.5 * arm
    parts = [
        solid(BOX, (-bx, -by, -bz, bx, by, bz), body_col),
        solid(BOX, (-0.7 * bx, by, -0.6 * bz, 0.7 * bx, by + 0.6 * by * rng.uniform(0.6, 1.4), 0.7 * bz), canopy_col),
    ]
    arm_r, motor_r, motor_h = 0.055 * arm, 0.12 * arm, 0.2 * arm
    for k, angle in enumerate((math.pi / 4, -math.pi / 4, 3 * math.pi / 4, -3 * math.pi / 4)):
        front = k < 2
        rot = _yaw_matrix(angle)
        parts.append(solid(CYLINDER, (2, 0.0, 0.0, arm_r, 0.1 * arm, arm), marker_col if front else arm_col, rot))
        tip = rot @ np.array([0.0, 0.0, arm])
        parts.append(solid(CYLINDER, (1, 0.0, 0.0, motor_r, -0.5 * motor_h, motor_h), motor_col, eye, tip))
        disc = Part(CYLINDER, (1, 0.0, 0.0, prop * arm, 0.0, 0.01 * arm), "paint", rotor_col, rotor_col, (0.0, 0.0))
        parts.append(DronePart(disc, eye, tip + np.array([0.0, 1.05 * motor_h, 0.0]), rotor=True))
    if rng.random() < 0.6:  # landing skids on two struts each
        skid_y, skid_x = -by - 0.35 * arm, 0.32 * arm
        for side in (-1.0, 1.0):
            parts.append(solid(CYLINDER, (2, side * skid_x, skid_y, 0.03 * arm, -0.5 * arm, 0.5 * arm), arm_col))
            for z in (-0.25 * arm, 0.25 * arm):
                parts.append(solid(CYLINDER, (1, side * skid_x, z, 0.025 * arm, skid_y, -by), arm_col))
    if rng.random() < 0.6:  # a camera pod under the nose
        parts.append(solid(SPHERE, (0.0, -by - 0.06 * arm, 0.8 * bz, 0.12 * arm), motor_col))
    radius = math.sqrt(0.5) * arm + prop * arm + 0.05 * arm
    radius = max(radius, math.hypot(bx, by + 0.5 * arm, bz))
    return DroneModel(tuple(parts), radius, width)


@dataclass(frozen=True)
class TargetLayer:
    """The drone's contribution to one image.

    ``colour`` (h, w, 3) float32 premultiplied BGR and ``alpha`` (h, w) float32 coverage in [0, 1] of
    the window whose top-left pixel is ``origin = (row, col)``; ``box`` is the tight xyxy box (pixel-edge
    coordinates, at sub-pixel resolution ``1 / ss``) of every sub-sample that sees the drone, or None.
    """

    colour: np.ndarray
    alpha: np.ndarray
    origin: tuple[int, int]
    box: np.ndarray | None
    ss: int


_CORNERS = np.array([[(k >> a) & 1 for a in range(3)] for k in range(8)], np.float64)


def _part_windows(model: DroneModel, body_rotation: np.ndarray, body_cam: np.ndarray, focal: float, size):
    """(P, 4) pixel-edge bounds ``(u0, v0, u1, v1)`` of each part's projected bounding box, or None when a
    corner lies behind the near plane (the camera inside or against the drone: nothing is drawn).

    ``body_rotation`` here maps body to camera coordinates and ``body_cam`` is the body origin in them.
    """
    w, h = size
    cx, cy = (w - 1) / 2.0 + 0.5, (h - 1) / 2.0 + 0.5  # principal point in edge coordinates
    out = np.empty((len(model.parts), 4))
    for k, dp in enumerate(model.parts):
        lo, hi = dp.part.bounds()
        local = lo + _CORNERS * (hi - lo)
        cam = (local @ dp.rotation.T + dp.offset) @ body_rotation.T + body_cam
        if cam[:, 2].min() < _NEAR:
            return None
        u, v = focal * cam[:, 0] / cam[:, 2] + cx, focal * cam[:, 1] / cam[:, 2] + cy
        out[k] = u.min(), v.min(), u.max(), v.max()
    return out


def render_target(
    model: DroneModel,
    body_rotation: np.ndarray,
    body_position: np.ndarray,
    cam_rotation: np.ndarray,
    cam_centre: np.ndarray,
    focal: float,
    size: tuple[int, int],
    sun_direction: np.ndarray,
    sun: float,
    ambient: float,
) -> TargetLayer | None:
    """Ray-cast the drone seen by a pinhole camera; None when no pixel of the image can see it.

    Rotations are body-to-world and camera-to-world (columns x right, y down, z forward for the
    camera); ``size = (width, height)``; the principal point is the image centre. The drone is hidden
    only by the ground plane ``Y = 0``, the one thing that can stand in front of it in the world.
    """
    w, h = size
    body_cam = (np.asarray(body_position, np.float64) - cam_centre) @ cam_rotation
    if body_cam[2] - model.radius < _NEAR:
        return None
    bounds = _part_windows(model, cam_rotation.T @ body_rotation, body_cam, focal, size)
    if bounds is None:
        return None
    c0, r0 = max(0, int(math.floor(bounds[:, 0].min()))), max(0, int(math.floor(bounds[:, 1].min())))
    c1, r1 = min(w, int(math.ceil(bounds[:, 2].max()))), min(h, int(math.ceil(bounds[:, 3].max())))
    if c0 >= c1 or r0 >= r1:
        return None
    ss = int(np.clip(math.ceil(_MIN_SUBSAMPLED / max(r1 - r0, c1 - c0)), 2, _MAX_SS))
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    sub = (np.arange(ss) + 0.5) / ss - 0.5  # sub-sample offsets from a pixel centre
    us = (np.arange(c0, c1)[:, None] + sub[None, :]).ravel()
    vs = (np.arange(r0, r1)[:, None] + sub[None, :]).ravel()
    ray_cam = np.empty((vs.size, us.size, 3))
    ray_cam[..., 0] = ((us - cx) / focal)[None, :]
    ray_cam[..., 1] = ((vs - cy) / focal)[:, None]
    ray_cam[..., 2] = 1.0  # so a hit's ray parameter is its depth along the optical axis
    ray_world = ray_cam @ cam_rotation.T
    with np.errstate(divide="ignore", invalid="ignore"):
        ground = np.where(ray_world[..., 1] < 0, -cam_centre[1] / ray_world[..., 1], np.inf)
    if cam_centre[1] <= 0:
        ground = np.zeros_like(ground)
    ray_body = ray_world @ body_rotation
    origin_body = (cam_centre - body_position) @ body_rotation
    # each part's window in sub-sample indices of the layer
    sub_win = np.empty((len(bounds), 4), np.int64)
    sub_win[:, [0, 2]] = np.clip(np.floor((bounds[:, [0, 2]] - c0) * ss) + [-1, 2], 0, us.size)
    sub_win[:, [1, 3]] = np.clip(np.floor((bounds[:, [1, 3]] - r0) * ss) + [-1, 2], 0, vs.size)
    solid_t, solid_id, solid_face, rotor_t = _trace(model, origin_body, ray_body, ground, sub_win)
    colour = np.zeros((*ground.shape, 3), np.float32)
    for k in np.unique(solid_id[solid_id >= 0]):
        dp = model.parts[int(k)]
        mask = solid_id == k
        local = (origin_body - dp.offset) @ dp.rotation + solid_t[mask][:, None] * (ray_body[mask] @ dp.rotation)
        normal = surface_coordinates(dp.part, local, solid_face[mask])[0]
        normal_world = normal @ (body_rotation @ dp.rotation).T
        light = ambient * (0.75 + 0.25 * normal_world[:, 1]) + sun * np.clip(normal_world @ sun_direction, 0, None)
        colour[mask] = np.asarray(dp.part.colour, np.float32) * light.astype(np.float32)[:, None]
    solid = (solid_id >= 0).astype(np.float32)
    rotor = np.where(rotor_t < solid_t, np.float32(ROTOR_ALPHA), np.float32(0.0))
    rotor_col = np.float32(ambient + 0.5 * sun) * np.asarray(_rotor_colour(model), np.float32)
    premult = rotor[..., None] * rotor_col + (1 - rotor[..., None]) * colour * solid[..., None]
    alpha = rotor + (1 - rotor) * solid
    return _reduce(premult, alpha, ss, (r0, c0))


def _trace(model: DroneModel, origin_body: np.ndarray, ray_body: np.ndarray, ground: np.ndarray, sub_win):
    """Nearest solid hit (ray parameter, part index or -1, face code) and nearest rotor hit of every
    sub-sample ray (body frame), each part traced only inside its own window; the ground hides all."""
    solid_t = ground.copy()
    solid_id = np.full(ground.shape, -1, np.int32)
    solid_face = np.zeros(ground.shape, np.int8)
    rotor_t = np.full(ground.shape, np.inf)
    for k, dp in enumerate(model.parts):
        a0, b0, a1, b1 = sub_win[k]
        if a0 >= a1 or b0 >= b1:
            continue
        win = (slice(b0, b1), slice(a0, a1))
        t, face = intersect(dp.part, (origin_body - dp.offset) @ dp.rotation, ray_body[win] @ dp.rotation)
        if dp.rotor:
            np.minimum(rotor_t[win], t, out=rotor_t[win])
            continue
        closer = t < solid_t[win]
        np.copyto(solid_t[win], t, where=closer)
        np.copyto(solid_id[win], k, where=closer)
        np.copyto(solid_face[win], face, where=closer)
    return solid_t, solid_id, solid_face, rotor_t


def _rotor_colour(model: DroneModel) -> tuple[float, float, float]:
    return next(dp.part.colour for dp in model.parts if dp.rotor)


def _reduce(premult: np.ndarray, alpha: np.ndarray, ss: int, origin: tuple[int, int]) -> TargetLayer | None:
    """Average ``ss x ss`` sub-samples into pixels; the box from the covered sub-samples."""
    rows, cols = alpha.shape[0] // ss, alpha.shape[1] // ss
    seen = alpha > 0
    if not seen.any():
        return None
    ys = np.flatnonzero(seen.any(1))
    xs = np.flatnonzero(seen.any(0))
    r0, c0 = origin
    box = np.array(
        [c0 + xs[0] / ss, r0 + ys[0] / ss, c0 + (xs[-1] + 1) / ss, r0 + (ys[-1] + 1) / ss], np.float32
    )  # sub-sample i of pixel u spans [u + i / ss, u + (i + 1) / ss] in edge coordinates
    pm = premult.reshape(rows, ss, cols, ss, 3).mean(axis=(1, 3))
    al = alpha.reshape(rows, ss, cols, ss).mean(axis=(1, 3))
    return TargetLayer(pm.astype(np.float32), al.astype(np.float32), origin, box, ss)
