"""Random scenes of the obstacle world: obstacles of drawn kinds and sizes ahead of a pose, and the
light, sky and ground they stand in (:class:`Environment`)."""

from __future__ import annotations

import colorsys
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uadlib.worlds.obstacles.catalogue import KINDS, Obstacle, car, float_colour, person, pick_colour, pole, tree, wall
from uadlib.worlds.obstacles.rig import Pose

_ORIGIN = Pose()  # the default pose of random_obstacles

_POLE_COLOURS = ((150, 150, 150), (110, 115, 120), (60, 90, 50), (50, 80, 110), (200, 200, 200), (40, 40, 40))
_FOLIAGE = ((40, 110, 50), (50, 130, 80), (30, 90, 40), (60, 140, 110), (40, 120, 150), (30, 80, 60))
_PAINT = ((235, 235, 235), (30, 30, 30), (175, 175, 170), (110, 110, 110), (40, 40, 170), (150, 80, 30), (60, 120, 40))
_WALL = ((150, 155, 160), (120, 125, 130), (150, 175, 190), (70, 80, 140), (190, 195, 200))


def random_obstacle(rng: np.random.Generator, kind: str, x: float, z: float) -> Obstacle:
    """One obstacle of ``kind`` standing at ``(x, z)``, its size, colour and texture seed drawn from ``rng``."""
    seed = int(rng.integers(2**31))
    if kind == "pole":
        r = float(rng.uniform(0.04, 0.25) if rng.random() < 0.8 else rng.uniform(0.25, 0.3))
        return pole(x, z, r, float(rng.uniform(2.5, 12.0)), _int_colour(pick_colour(rng, _POLE_COLOURS)), seed)
    if kind == "tree":
        conifer = bool(rng.random() < 0.3)
        height = float(rng.uniform(3.0, 14.0))
        crown_r = float(np.clip(height * rng.uniform(0.15, 0.3), 0.8, 3.5))
        trunk = float(np.clip(crown_r * rng.uniform(0.06, 0.12), 0.08, 0.4))
        crown_h = (
            height * rng.uniform(0.6, 0.85)
            if conifer
            else min(max(2 * crown_r, height * rng.uniform(0.4, 0.65)), 0.85 * height)
        )
        crown_h = max(crown_h, 2 * crown_r) if not conifer else crown_h
        if crown_h >= height:  # a low round crown: shrink it to fit the tree
            crown_r, crown_h = 0.42 * height, 0.84 * height
        return tree(x, z, height, trunk, crown_r, crown_h, conifer, _int_colour(pick_colour(rng, _FOLIAGE)), seed)
    if kind == "person":
        shirt = _int_colour(np.clip(np.asarray(_random_bgr(rng)), 0, 255))
        return person(
            x, z, float(rng.uniform(1.5, 1.95)), float(rng.uniform(0.18, 0.26)), float(rng.uniform(-np.pi, np.pi)),
            shirt, seed,
        )  # fmt: skip
    if kind == "car":
        paint = pick_colour(rng, _PAINT) if rng.random() < 0.8 else _random_bgr(rng)
        return car(
            x,
            z,
            float(rng.uniform(3.5, 5.0)),
            float(rng.uniform(1.6, 2.0)),
            float(rng.uniform(1.4, 1.9)),
            float(rng.uniform(-np.pi, np.pi)),
            _int_colour(paint),
            seed,
        )
    return wall(
        x,
        z,
        float(rng.uniform(3.0, 20.0)),
        float(rng.uniform(2.0, 8.0)),
        float(rng.uniform(0.15, 0.5)),
        float(rng.uniform(-0.6, 0.6)),
        _int_colour(pick_colour(rng, _WALL)),
        seed,
    )


def _random_bgr(rng: np.random.Generator) -> tuple[float, float, float]:
    """A random saturated-to-grey BGR colour (clothes, unusual car paint)."""
    r, g, b = colorsys.hsv_to_rgb(rng.random(), rng.uniform(0.2, 0.9), rng.uniform(0.25, 0.95))
    return (255.0 * b, 255.0 * g, 255.0 * r)


def _int_colour(bgr: Sequence[float]) -> tuple[int, int, int]:
    return (int(round(bgr[0])), int(round(bgr[1])), int(round(bgr[2])))


def random_obstacles(
    rng: np.random.Generator,
    n: int | tuple[int, int] = (2, 8),
    distance: tuple[float, float] = (1.0, 15.0),
    kinds: Sequence[str] = ("pole", "tree", "person", "car"),
    pose: Pose = _ORIGIN,
    half_width: float = 6.0,
) -> list[Obstacle]:
    """Random obstacles ahead of ``pose``: ``n`` (or a count drawn from ``n = (lo, hi)``, inclusive) of
    uniformly chosen ``kinds`` with sizes drawn from the ranges the factories document.

    Each centre lies ``distance`` metres ahead along the heading (uniform) and up to ``half_width``
    to either side; obstacles do not overlap and the camera stays at least 0.5 m clear of them
    (a placement that cannot satisfy both after 50 tries is dropped, so fewer may come back).
    """
    if isinstance(n, (tuple, list)):
        lo, hi = int(n[0]), int(n[1])
        if not 0 <= lo <= hi:
            raise ValueError(f"random_obstacles: n must satisfy 0 <= lo <= hi, got {n}")
        count = int(rng.integers(lo, hi + 1))
    else:
        count = int(n)
        if count < 0:
            raise ValueError(f"random_obstacles: n must be non-negative, got {n}")
    near, far = float(distance[0]), float(distance[1])
    if not 0 <= near <= far:
        raise ValueError(f"random_obstacles: distance must satisfy 0 <= near <= far, got {distance}")
    for kind in kinds:
        if kind not in KINDS:
            raise ValueError(f"random_obstacles: unknown kind {kind!r}, expected some of {KINDS}")
    if not kinds and count:
        raise ValueError("random_obstacles: kinds is empty")
    fwd = np.array([math.sin(pose.yaw), math.cos(pose.yaw)])
    right = np.array([math.cos(pose.yaw), -math.sin(pose.yaw)])
    camera = pose.centre[None, :]
    placed: list[Obstacle] = []
    for _ in range(count):
        kind = kinds[int(rng.integers(len(kinds)))]
        for _try in range(50):
            ahead, side = rng.uniform(near, far), rng.uniform(-half_width, half_width)
            gx, gz = np.array([pose.x, pose.z]) + ahead * fwd + side * right
            ob = random_obstacle(rng, kind, float(gx), float(gz))
            apart = all(
                math.hypot(ob.x - o.x, ob.z - o.z) > ob.footprint_radius + o.footprint_radius + 0.2 for o in placed
            )
            if apart and ob.clearance(camera)[0] > 0.5:
                placed.append(ob)
                break
    return placed


# ---------------------------------------------------------------------------------------------
# light, sky and ground


@dataclass(frozen=True)
class Environment:
    """Light, sky and ground of a scene (the world's look apart from the obstacles).

    ``sun_azimuth`` is measured like yaw (0: the sun lies towards +Z, positive towards +X),
    ``sun_elevation`` above the horizon, both radians. ``sun`` and ``ambient`` scale the direct and
    the sky light; colours are BGR. ``ground_seed`` shifts the ground's pattern.
    """

    sun_azimuth: float = 2.4
    sun_elevation: float = 0.75
    sun: float = 0.8
    ambient: float = 0.5
    sky_zenith: tuple[float, float, float] = (200.0, 140.0, 90.0)
    sky_horizon: tuple[float, float, float] = (235.0, 215.0, 200.0)
    grass: tuple[float, float, float] = (60.0, 125.0, 95.0)
    soil: tuple[float, float, float] = (70.0, 100.0, 125.0)
    ground_seed: int = 0
    shadows: bool = True

    @property
    def sun_direction(self) -> np.ndarray:
        """Unit world vector towards the sun."""
        ce = math.cos(self.sun_elevation)
        return np.array(
            [ce * math.sin(self.sun_azimuth), math.sin(self.sun_elevation), ce * math.cos(self.sun_azimuth)]
        )


def random_environment(rng: np.random.Generator) -> Environment:
    """A random daylight environment: sun position and strength, sky tint, grass / dry grass / soil ground."""
    ground = int(rng.integers(4))
    grass, soil = [
        ((60, 125, 95), (70, 100, 125)),
        ((70, 140, 150), (80, 110, 140)),
        ((90, 120, 130), (100, 110, 115)),
        ((50, 105, 70), (60, 80, 95)),
    ][ground]
    jitter = rng.uniform(0.85, 1.15, 6)
    overcast = rng.random() < 0.25
    zenith = np.array([200.0, 140.0, 90.0]) if not overcast else np.array([190.0, 185.0, 180.0])
    return Environment(
        sun_azimuth=float(rng.uniform(-np.pi, np.pi)),
        sun_elevation=float(rng.uniform(0.35, 1.25)),
        sun=float(rng.uniform(0.2, 0.45) if overcast else rng.uniform(0.6, 0.95)),
        ambient=float(rng.uniform(0.6, 0.8) if overcast else rng.uniform(0.4, 0.6)),
        sky_zenith=float_colour(np.clip(zenith * rng.uniform(0.9, 1.1, 3), 0, 255)),
        sky_horizon=float_colour(np.clip(np.array([235.0, 220.0, 205.0]) * rng.uniform(0.9, 1.08, 3), 0, 255)),
        grass=float_colour(np.clip(np.array(grass) * jitter[:3], 0, 255)),
        soil=float_colour(np.clip(np.array(soil) * jitter[3:], 0, 255)),
        ground_seed=int(rng.integers(2**31)),
        shadows=True,
    )
