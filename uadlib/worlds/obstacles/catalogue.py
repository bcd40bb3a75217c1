"""The obstacles of the avoidance world: poles, trees, persons, cars and walls standing on the ground.

An :class:`Obstacle` is a frozen record of its kind, position and shape; ``_parts`` turns it into
the primitives the ray caster intersects (cylinders, spheres, boxes, cones in the obstacle's own
frame), each with its material and colours. The factories (:func:`pole`, :func:`tree`, ...) give
every kind the sizes of its real counterpart.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uadlib.worlds.obstacles import textures as tex
from uadlib.worlds.obstacles.geometry import BOX, CONE, CYLINDER, SPHERE, Part, signed_distance, wrap_scale

KINDS = ("pole", "tree", "person", "car", "wall")


@dataclass(frozen=True)
class Obstacle:
    """One obstacle standing on the ground at ``(x, z)``; its shape parameters by kind:

    * ``pole``: a vertical cylinder of ``radius`` and ``height``.
    * ``tree``: a trunk cylinder of ``radius`` and a crown reaching ``height``: a vertical capsule
      (a sphere when ``crown_height == 2 * crown_radius``) of ``crown_radius`` and total height
      ``crown_height``, or for ``conifer`` a cone of base radius ``crown_radius`` and height ``crown_height``.
    * ``person``: ``height`` tall, ``radius`` half the shoulder width; legs, torso and arms are
      cylinders, the head a sphere (with hair); faces along ``yaw``.
    * ``car``: a box body and a glass cabin box, ``length`` along its heading ``yaw``, ``width``,
      ``height``, with four wheels.
    * ``wall``: a box ``width`` wide (along its face), ``height`` tall and ``thickness`` thick; at
      ``yaw = 0`` its face looks along -Z (towards a camera at the origin).

    ``colour`` is the BGR base colour (pole paint, foliage, shirt, car paint, wall); ``texture_seed``
    picks the pattern offsets and the secondary colours (bark, trousers, skin, hair).
    """

    kind: str
    x: float
    z: float
    radius: float = 0.1
    height: float = 2.0
    width: float = 0.0
    length: float = 0.0
    thickness: float = 0.0
    yaw: float = 0.0
    crown_radius: float = 0.0
    crown_height: float = 0.0
    conifer: bool = False
    colour: tuple[int, int, int] = (128, 128, 128)
    texture_seed: int = 0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Obstacle.kind must be one of {KINDS}, got {self.kind!r}")
        need = {
            "pole": ("radius", "height"),
            "tree": ("radius", "height", "crown_radius", "crown_height"),
            "person": ("radius", "height"),
            "car": ("length", "width", "height"),
            "wall": ("width", "height", "thickness"),
        }[self.kind]
        for name in need:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"Obstacle({self.kind}).{name} must be positive, got {value}")
        if len(self.colour) != 3 or not all(0 <= c <= 255 for c in self.colour):
            raise ValueError(f"Obstacle.colour must be three values in 0..255 (BGR), got {self.colour}")
        if int(self.texture_seed) < 0:
            raise ValueError(f"Obstacle.texture_seed must be non-negative, got {self.texture_seed}")
        if self.kind == "tree":
            if self.crown_height >= self.height:
                raise ValueError(f"Obstacle(tree): crown_height {self.crown_height} must be below height {self.height}")
            if not self.conifer and self.crown_height < 2 * self.crown_radius - 1e-9:
                raise ValueError(
                    f"Obstacle(tree): a round crown needs crown_height >= 2 * crown_radius, "
                    f"got {self.crown_height} < 2 * {self.crown_radius}"
                )

    @property
    def footprint_radius(self) -> float:
        """Radius of a ground circle around ``(x, z)`` that holds the obstacle (for placement)."""
        if self.kind == "tree":
            return max(self.radius, self.crown_radius)
        if self.kind == "person":
            return self.radius + 0.12
        if self.kind == "car":
            return 0.5 * math.hypot(self.length, self.width) + 0.02
        if self.kind == "wall":
            return 0.5 * math.hypot(self.width, self.thickness)
        return self.radius

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3) in the obstacle's frame (origin at its ground centre, z along ``yaw``)."""
        p = np.asarray(points, np.float64).reshape(-1, 3)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dz = p[:, 0] - self.x, p[:, 2] - self.z
        return np.stack([c * dx - s * dz, p[:, 1], s * dx + c * dz], axis=1)

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """(N,3) world points -> (N,) Euclidean distance to the obstacle's surface (negative inside).

        Exact outside (the minimum over its convex parts); inside, the depth below the nearest part's surface.
        """
        q = self.to_local(points)
        return np.min([signed_distance(part, q) for part in obstacle_parts(self)], axis=0)


def float_colour(bgr: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """A BGR colour as three Python floats (hashable, for the cached parts)."""
    return (float(bgr[0]), float(bgr[1]), float(bgr[2]))


def _shade(bgr: Sequence[float], factor: float) -> tuple[float, float, float]:
    return float_colour(np.clip(np.asarray(bgr, np.float64) * factor, 0, 255))


def pick_colour(
    rng: np.random.Generator, options: Sequence[Sequence[float]], jitter: float = 0.12
) -> tuple[float, float, float]:
    """One of ``options`` drawn by ``rng``, each channel scaled by up to ``jitter`` either way."""
    base = np.asarray(options[int(rng.integers(len(options)))], np.float64)
    return float_colour(np.clip(base * rng.uniform(1 - jitter, 1 + jitter, 3), 0, 255))


_BARK = ((40, 55, 75), (60, 75, 95), (85, 95, 105), (30, 40, 55))
_SKIN = ((90, 120, 170), (120, 160, 215), (60, 85, 125), (140, 180, 230))
_HAIR = ((20, 25, 30), (30, 50, 80), (60, 110, 160), (150, 155, 160))
_TROUSERS = ((70, 40, 30), (30, 30, 30), (100, 100, 100), (90, 130, 150), (120, 90, 60))
_GLASS = (55, 45, 40)
_GLASS_SKY = (150, 130, 115)  # reflections of the sky in the windows
_RUBBER = (25, 25, 28)


@functools.lru_cache(maxsize=4096)
def obstacle_parts(ob: Obstacle) -> tuple[Part, ...]:
    """The obstacle's primitives in its local frame, with their materials and colours."""
    rng = np.random.default_rng([ob.texture_seed, 7])
    main = float_colour(ob.colour)

    def offset() -> tuple[float, float]:
        o = rng.uniform(0, tex.MACRO_SCALE * tex.TILE_PERIOD_M, 2)
        return float(o[0]), float(o[1])

    def cylinder(axis, c1, c2, r, a0, a1, material, colour, colour2, wrap=True):
        scale = wrap_scale(2 * math.pi * r) if wrap else 1.0
        return Part(CYLINDER, (axis, c1, c2, r, a0, a1), material, colour, colour2, offset(), scale)

    if ob.kind == "pole":
        return (cylinder(1, 0.0, 0.0, ob.radius, 0.0, ob.height, "metal", main, _shade(main, 0.55)),)
    if ob.kind == "tree":
        bark = pick_colour(rng, _BARK)
        foliage2 = _shade(main, rng.uniform(0.45, 0.7))
        r_c, top = ob.crown_radius, ob.height
        crown_base = top - ob.crown_height
        scale = wrap_scale(2 * math.pi * r_c)
        parts = []
        if ob.conifer:
            parts.append(Part(CONE, (0.0, 0.0, r_c, crown_base, top), "foliage", main, foliage2, offset(), scale))
            trunk_top = crown_base + 0.3 * ob.crown_height
        else:
            y_hi, y_lo = top - r_c, crown_base + r_c
            off = offset()
            parts.append(Part(SPHERE, (0.0, y_hi, 0.0, r_c), "foliage", main, foliage2, off, scale))
            if y_hi - y_lo > 1e-6:
                parts.append(Part(SPHERE, (0.0, y_lo, 0.0, r_c), "foliage", main, foliage2, off, scale))
                parts.append(Part(CYLINDER, (1, 0.0, 0.0, r_c, y_lo, y_hi), "foliage", main, foliage2, off, scale))
            trunk_top = y_lo
        parts.append(cylinder(1, 0.0, 0.0, ob.radius, 0.0, trunk_top, "bark", bark, _shade(bark, 0.6)))
        return tuple(parts)
    if ob.kind == "person":
        h, r = ob.height, ob.radius
        trousers, skin, hair = pick_colour(rng, _TROUSERS), pick_colour(rng, _SKIN, 0.05), pick_colour(rng, _HAIR)
        shirt2 = _shade(main, 0.7)
        head_r = 0.056 * h
        head_c = h - 1.12 * head_r  # the hair sphere's top is the person's height
        torso_top = head_c - 0.95 * head_r - 0.02 * h
        hip = 0.47 * h
        leg_r = 0.3 * r
        arm_r = 0.2 * r
        torso_r = 0.72 * r
        parts = [
            cylinder(1, -0.42 * r, 0.0, leg_r, 0.0, hip + 0.02 * h, "cloth", trousers, _shade(trousers, 0.7)),
            cylinder(1, 0.42 * r, 0.0, leg_r, 0.0, hip + 0.02 * h, "cloth", trousers, _shade(trousers, 0.7)),
            cylinder(1, 0.0, 0.0, torso_r, hip, torso_top, "cloth", main, shirt2),
            cylinder(1, -(torso_r + arm_r), 0.0, arm_r, hip - 0.02 * h, torso_top - 0.01 * h, "cloth", main, shirt2),
            cylinder(1, torso_r + arm_r, 0.0, arm_r, hip - 0.02 * h, torso_top - 0.01 * h, "cloth", main, shirt2),
            Part(SPHERE, (0.0, head_c, 0.0, head_r), "skin", skin, _shade(skin, 0.85), offset(), 4.0),
            Part(
                SPHERE, (0.0, head_c + 0.14 * head_r, -0.08 * head_r, 0.98 * head_r), "hair", hair, hair, offset(), 4.0
            ),
        ]
        return tuple(parts)
    if ob.kind == "car":
        L, W, H = ob.length, ob.width, ob.height
        wheel_r = min(0.34, 0.24 * H)
        body_lo, body_hi = 0.6 * wheel_r, 0.62 * H
        cab_len = 0.52 * L
        cab_z = -0.06 * L
        doors = (cab_z - 0.02 * L, cab_z + 0.22 * L, 0.5 * L - 0.16 * L)
        body = Part(
            BOX,
            (-W / 2, body_lo, -L / 2, W / 2, body_hi, L / 2),
            "paint",
            main,
            _shade(main, 0.75),
            offset(),
            grooves=doors,
            groove_axis=2,
        )
        cabin = Part(
            BOX,
            (-0.45 * W, body_hi, cab_z - cab_len / 2, 0.45 * W, 0.95 * H, cab_z + cab_len / 2),
            "glass",
            _GLASS,
            _GLASS_SKY,
            offset(),
        )
        roof = Part(
            BOX,
            (-0.44 * W, 0.95 * H, cab_z - 0.48 * cab_len, 0.44 * W, H, cab_z + 0.46 * cab_len),
            "paint",
            main,
            _shade(main, 0.75),
            offset(),
        )
        wheels = tuple(
            Part(CYLINDER, (0, wheel_r, wz, wheel_r, -W / 2 - 0.01, W / 2 + 0.01), "rubber", _RUBBER, _RUBBER, offset())
            for wz in (-0.33 * L, 0.31 * L)
        )
        return (body, cabin, roof, *wheels)
    W, H, T = ob.width, ob.height, ob.thickness
    panel = float(rng.uniform(2.0, 3.5))
    n_joints = int(W // panel)
    joints = tuple(float(-W / 2 + panel * (k + 1)) for k in range(n_joints) if panel * (k + 1) < W - 0.2)
    return (
        Part(
            BOX,
            (-W / 2, 0.0, -T / 2, W / 2, H, T / 2),
            "concrete",
            main,
            _shade(main, rng.uniform(0.6, 0.85)),
            offset(),
            grooves=joints,
            groove_axis=0,
        ),
    )


def pole(
    x: float,
    z: float,
    radius: float = 0.08,
    height: float = 6.0,
    colour: tuple[int, int, int] = (150, 150, 150),
    texture_seed: int = 0,
) -> Obstacle:
    """A pole (street light, utility or sign pole): radius 0.03-0.3 m, height 2-12 m."""
    return Obstacle("pole", x, z, radius=radius, height=height, colour=colour, texture_seed=texture_seed)


def tree(
    x: float,
    z: float,
    height: float = 7.0,
    trunk_radius: float = 0.18,
    crown_radius: float = 2.0,
    crown_height: float | None = None,
    conifer: bool = False,
    colour: tuple[int, int, int] = (50, 120, 60),
    texture_seed: int = 0,
) -> Obstacle:
    """A tree: height 3-15 m, trunk radius 0.08-0.4 m, crown radius 0.8-3.5 m.

    The crown height defaults to 2.4 crown radii (round) or 0.7 of the height (conifer).
    """
    if crown_height is None:
        crown_height = 0.7 * height if conifer else min(2.4 * crown_radius, 0.85 * height)
    return Obstacle(
        "tree",
        x,
        z,
        radius=trunk_radius,
        height=height,
        crown_radius=crown_radius,
        crown_height=crown_height,
        conifer=conifer,
        colour=colour,
        texture_seed=texture_seed,
    )


def person(
    x: float,
    z: float,
    height: float = 1.75,
    radius: float = 0.22,
    yaw: float = 0.0,
    colour: tuple[int, int, int] = (140, 60, 40),
    texture_seed: int = 0,
) -> Obstacle:
    """A standing person: height 1.5-1.95 m, radius (half the shoulder width) 0.18-0.26 m, facing ``yaw``."""
    return Obstacle("person", x, z, radius=radius, height=height, yaw=yaw, colour=colour, texture_seed=texture_seed)


def car(
    x: float,
    z: float,
    length: float = 4.4,
    width: float = 1.8,
    height: float = 1.5,
    yaw: float = 0.0,
    colour: tuple[int, int, int] = (40, 40, 170),
    texture_seed: int = 0,
) -> Obstacle:
    """A car: length 3.5-5 m, width 1.6-2 m, height 1.4-1.9 m, heading ``yaw`` (0: along +Z)."""
    return Obstacle(
        "car", x, z, length=length, width=width, height=height, yaw=yaw, colour=colour, texture_seed=texture_seed
    )


def wall(
    x: float,
    z: float,
    width: float = 8.0,
    height: float = 3.0,
    thickness: float = 0.25,
    yaw: float = 0.0,
    colour: tuple[int, int, int] = (150, 155, 160),
    texture_seed: int = 0,
) -> Obstacle:
    """A wall: width 3-20 m, height 2-8 m, thickness 0.15-0.5 m; at ``yaw = 0`` it spans X and faces -Z."""
    return Obstacle(
        "wall", x, z, width=width, height=height, thickness=thickness, yaw=yaw, colour=colour, texture_seed=texture_seed
    )
