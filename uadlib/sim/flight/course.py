"""Obstacle courses of the avoidance flight (paper 000, Sec. 3.3): a straight preset path and seeded obstacles.

A course is a preset path (from the start straight along +Z to the goal, at a cruise altitude) and
obstacles drawn by seed around it: poles, trees and people, some of them on or next to the path so
that the drone has to avoid them, and in some courses a wall across the path with a way around one of
its ends. Every obstacle is planned as a footprint on the ground, a capsule (a segment swept by a
radius: a circle for the round kinds, a thick line for a wall), so that the spacing rules are exact:

- no footprint within ``start_clear_m`` of the start or ``goal_clear_m`` of the goal;
- any two footprints at least ``min_gap_m`` apart (surface to surface), wide enough for the drone to
  pass between them;
- a wall covers the path and ends ``wall_overhang_m`` to one side of it; the other end reaches
  ``wall_reach_m`` to the other side, and nothing comes within ``min_gap_m`` of it, so the way round
  its short end stays open.

The rendered obstacles (:mod:`uadlib.worlds.obstacles`) are built from the footprints.

Two suites (``make_course(seed, suite=...)``): ``"standard"``, the courses above, and ``"hard"``,
courses of the :data:`HARD_FAMILIES` (today one, dense clutter) on which the centre depth alone
fails more often than with the detector's boxes (docs/flight.md, "The hard suite").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from uadlib.worlds.obstacles import Obstacle, person, pole, tree, wall

ROUND_KINDS = ("pole", "tree", "person")
SUITES = ("standard", "hard")


@dataclass(frozen=True)
class PresetPath:
    """The straight preset path from ``start`` to ``goal`` (ground coordinates (x, z), metres) at ``altitude``."""

    start: tuple[float, float] = (0.0, 0.0)
    goal: tuple[float, float] = (0.0, 36.0)
    altitude: float = 2.0

    def __post_init__(self) -> None:
        if self.length <= 0:
            raise ValueError(f"PresetPath: start {self.start} and goal {self.goal} must differ")
        if not self.altitude > 0:
            raise ValueError(f"PresetPath.altitude must be > 0, got {self.altitude}")

    @property
    def length(self) -> float:
        return float(np.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1]))

    @property
    def direction(self) -> np.ndarray:
        """Unit vector (x, z) from start to goal."""
        return (np.asarray(self.goal, np.float64) - np.asarray(self.start, np.float64)) / self.length

    @property
    def yaw(self) -> float:
        """Heading of the path: yaw 0 looks along +Z, positive yaw turns right towards +X."""
        d = self.direction
        return float(np.arctan2(d[0], d[1]))

    def project(self, xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(along, lateral) of ground points (..., 2): distance along the path from the start, and the
        signed offset from its line, positive to the right of the direction of travel."""
        rel = np.asarray(xz, np.float64) - np.asarray(self.start, np.float64)
        d = self.direction
        along = rel[..., 0] * d[0] + rel[..., 1] * d[1]
        # Right of travel: yaw +90°, i.e. (x, z) = (d_z, -d_x).
        lateral = rel[..., 0] * d[1] - rel[..., 1] * d[0]
        return along, lateral

    def point_at(self, along: np.ndarray | float, lateral: np.ndarray | float = 0.0) -> np.ndarray:
        """Ground points (..., 2) at ``along`` metres from the start and ``lateral`` to the right (the
        inverse of :meth:`project`; ``along`` may lie beyond the goal)."""
        a = np.asarray(along, np.float64)[..., None]
        lat = np.asarray(lateral, np.float64)[..., None]
        d = self.direction
        right = np.array([d[1], -d[0]])
        return np.asarray(self.start, np.float64) + a * d + lat * right


@dataclass(frozen=True)
class Footprint:
    """An obstacle's ground footprint: the points within ``radius`` of the segment ``a``-``b`` ((x, z)
    metres; ``a == b`` for a round obstacle)."""

    kind: str
    a: tuple[float, float]
    b: tuple[float, float]
    radius: float

    @property
    def centre(self) -> np.ndarray:
        return (np.asarray(self.a) + np.asarray(self.b)) / 2


@dataclass(frozen=True)
class CourseConfig:
    """How courses are drawn.

    Attributes:
        length_m, altitude_m: the preset path (straight along +Z from the origin) and its height.
        n_obstacles: (min, max) round obstacles per course, inclusive.
        on_path_fraction: share of them placed on or next to the path (|lateral| <= ``near_path_m``).
        near_path_m: lateral band of the on-path obstacles.
        half_width_m: lateral band of the others.
        kinds, kind_weights: the round kinds and their relative frequencies.
        wall_probability: chance that a course has a wall across the path.
        wall_overhang_m: (min, max) of how far the wall's short end reaches past the path.
        wall_reach_m: (min, max) of how far its long end reaches to the other side.
        wall_height_m, wall_thickness_m: its size.
        min_gap_m: smallest surface-to-surface distance between two footprints.
        start_clear_m, goal_clear_m: free radius around the start and the goal.
        placement_tries: candidate positions drawn per obstacle before it is left out.
    """

    length_m: float = 36.0
    altitude_m: float = 2.0
    n_obstacles: tuple[int, int] = (5, 9)
    on_path_fraction: float = 0.5
    near_path_m: float = 0.8
    half_width_m: float = 7.0
    kinds: tuple[str, ...] = ROUND_KINDS
    kind_weights: tuple[float, ...] = (0.4, 0.35, 0.25)
    wall_probability: float = 0.35
    wall_overhang_m: tuple[float, float] = (0.8, 2.0)
    wall_reach_m: tuple[float, float] = (3.0, 5.0)
    wall_height_m: float = 3.5
    wall_thickness_m: float = 0.3
    min_gap_m: float = 2.0
    start_clear_m: float = 7.0
    goal_clear_m: float = 3.0
    placement_tries: int = 60

    def __post_init__(self) -> None:
        if self.length_m <= self.start_clear_m + self.goal_clear_m:
            raise ValueError(
                f"CourseConfig.length_m ({self.length_m}) must exceed start_clear_m + goal_clear_m "
                f"({self.start_clear_m + self.goal_clear_m})"
            )
        lo, hi = self.n_obstacles
        if not 0 <= lo <= hi:
            raise ValueError(
                f"CourseConfig.n_obstacles must be (min, max) with 0 <= min <= max, got {self.n_obstacles}"
            )
        if not 0 <= self.on_path_fraction <= 1 or not 0 <= self.wall_probability <= 1:
            raise ValueError("CourseConfig.on_path_fraction and wall_probability must be in [0, 1]")
        unknown = sorted(set(self.kinds) - set(ROUND_KINDS))
        if unknown or not self.kinds:
            raise ValueError(f"CourseConfig.kinds must be a non-empty subset of {ROUND_KINDS}, got {self.kinds}")
        if len(self.kind_weights) != len(self.kinds) or min(self.kind_weights) < 0 or sum(self.kind_weights) <= 0:
            raise ValueError("CourseConfig.kind_weights needs one non-negative weight per kind, not all zero")
        if self.min_gap_m < 0:
            raise ValueError(f"CourseConfig.min_gap_m must be >= 0, got {self.min_gap_m}")


@dataclass(frozen=True)
class Course:
    """A preset path with its obstacles (rendered objects and their planned footprints, same order)."""

    seed: int
    path: PresetPath
    obstacles: tuple[Obstacle, ...]
    footprints: tuple[Footprint, ...]
    config: CourseConfig = field(default_factory=CourseConfig)
    family: str = "standard"

    @property
    def has_wall(self) -> bool:
        return any(f.kind == "wall" for f in self.footprints)


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (N, M) from points (N, 2) to segments a-b (M, 2 each); a == b gives point distances."""
    p = np.asarray(points, np.float64)[:, None, :]
    a = np.asarray(a, np.float64)[None, :, :]
    ab = np.asarray(b, np.float64)[None, :, :] - a
    num = np.sum((p - a) * ab, axis=-1)
    denom = np.broadcast_to(np.sum(ab * ab, axis=-1), num.shape)
    t = np.divide(num, denom, out=np.zeros(num.shape), where=denom > 0)
    closest = a + np.clip(t, 0.0, 1.0)[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def _segments_cross(a1: np.ndarray, b1: np.ndarray, a2: np.ndarray, b2: np.ndarray) -> np.ndarray:
    """(M,) whether the segment a1-b1 (2,) properly crosses each segment a2-b2 (M, 2)."""

    def side(o, p, q):
        return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) - (p[..., 1] - o[..., 1]) * (q[..., 0] - o[..., 0])

    d1, d2 = side(a2, b2, a1), side(a2, b2, b1)
    d3, d4 = side(a1, b1, a2), side(a1, b1, b2)
    return (d1 * d2 < 0) & (d3 * d4 < 0)


def footprint_gaps(candidate: Footprint, placed: list[Footprint]) -> np.ndarray:
    """Surface-to-surface distance (M,) from ``candidate`` to each placed footprint (negative: overlap).

    Two segments that do not cross are nearest at an end of one of them, so the four end-to-segment
    distances give the exact segment distance.
    """
    if not placed:
        return np.zeros(0)
    a2 = np.array([f.a for f in placed], np.float64)
    b2 = np.array([f.b for f in placed], np.float64)
    r2 = np.array([f.radius for f in placed], np.float64)
    a1, b1 = np.asarray(candidate.a, np.float64), np.asarray(candidate.b, np.float64)
    ends_to_placed = segment_distance(np.stack([a1, b1]), a2, b2).min(axis=0)
    placed_ends = segment_distance(np.concatenate([a2, b2]), a1[None], b1[None])[:, 0]
    to_candidate = np.minimum(placed_ends[: len(placed)], placed_ends[len(placed) :])
    dist = np.minimum(ends_to_placed, to_candidate)
    dist = np.where(_segments_cross(a1, b1, a2, b2), 0.0, dist)
    return dist - r2 - candidate.radius


_COLOURS = {
    "pole": ((150, 150, 150), (110, 115, 120), (60, 90, 50), (50, 80, 110), (200, 200, 200), (40, 40, 40)),
    "tree": ((40, 110, 50), (50, 130, 80), (30, 90, 40), (60, 140, 110), (30, 80, 60)),
    "person": ((140, 60, 40), (40, 40, 160), (60, 140, 60), (200, 200, 200), (40, 40, 40), (30, 160, 200)),
    "wall": ((150, 155, 160), (120, 125, 130), (150, 175, 190), (70, 80, 140)),
}


def _round_obstacle(kind: str, rng: np.random.Generator) -> Obstacle:
    """A round obstacle of ``kind`` at the origin with drawn size, colour and texture (moved when placed).

    Sizes: poles 0.1-0.2 m in radius (street-light and utility poles; thinner ones cover less than the
    planner's 10 % of the centre region until they are very close), 4-6 m tall; trees 4.5-6.5 m with
    crowns of 0.8-1.3 m radius; people 1.6-1.9 m.
    """
    palette = _COLOURS[kind]
    colour = palette[int(rng.integers(len(palette)))]
    seed = int(rng.integers(0, 2**31 - 1))
    if kind == "pole":
        return pole(0.0, 0.0, float(rng.uniform(0.1, 0.2)), float(rng.uniform(4.0, 6.0)), colour, seed)
    if kind == "tree":
        height = float(rng.uniform(4.5, 6.5))
        crown = float(rng.uniform(0.8, 1.3))
        return tree(0.0, 0.0, height, float(rng.uniform(0.12, 0.22)), crown, colour=colour, texture_seed=seed)
    return person(
        0.0, 0.0, float(rng.uniform(1.6, 1.9)), float(rng.uniform(0.18, 0.26)), float(rng.uniform(-np.pi, np.pi)),
        colour, seed,
    )  # fmt: skip


def footprint_of(obstacle: Obstacle) -> Footprint:
    """The ground footprint of an obstacle: its ``footprint_radius`` circle, or a wall's centre line
    swept by half its thickness."""
    if obstacle.kind == "wall":
        # The wall's local x axis (along its face) is (cos yaw, -sin yaw) in world (x, z).
        half = obstacle.width / 2
        ux, uz = math.cos(obstacle.yaw), -math.sin(obstacle.yaw)
        a = (obstacle.x - half * ux, obstacle.z - half * uz)
        b = (obstacle.x + half * ux, obstacle.z + half * uz)
        return Footprint("wall", a, b, obstacle.thickness / 2)
    return Footprint(obstacle.kind, (obstacle.x, obstacle.z), (obstacle.x, obstacle.z), obstacle.footprint_radius)


def _admissible(fp: Footprint, placed: list[Footprint], path: PresetPath, cfg: CourseConfig) -> bool:
    ends = np.array([path.start, path.goal], np.float64)
    d_ends = segment_distance(ends, np.array([fp.a]), np.array([fp.b]))[:, 0] - fp.radius
    if d_ends[0] < cfg.start_clear_m or d_ends[1] < cfg.goal_clear_m:
        return False
    gaps = footprint_gaps(fp, placed)
    return bool(np.all(gaps >= cfg.min_gap_m))


def _draw_wall(path: PresetPath, rng: np.random.Generator, cfg: CourseConfig) -> Obstacle:
    """A wall across the path, between 45 and 70 % of its length, its short end on a random side."""
    along = float(rng.uniform(0.45, 0.7) * path.length)
    side = 1.0 if rng.random() < 0.5 else -1.0  # the side of the short end (the way round)
    short = float(rng.uniform(*cfg.wall_overhang_m))
    long = float(rng.uniform(*cfg.wall_reach_m))
    centre = path.point_at(along, side * (short - long) / 2)
    palette = _COLOURS["wall"]
    colour = palette[int(rng.integers(len(palette)))]
    return wall(
        float(centre[0]),
        float(centre[1]),
        width=short + long,
        height=cfg.wall_height_m,
        thickness=cfg.wall_thickness_m,
        yaw=path.yaw,  # the wall's face looks back along the path
        colour=colour,
        texture_seed=int(rng.integers(0, 2**31 - 1)),
    )


def make_course(seed: int, config: CourseConfig | None = None, suite: str = "standard") -> Course:
    """The course of ``seed`` (>= 0) in ``suite`` (:data:`SUITES`): the same seed, config and suite always
    give the same course.

    ``"standard"`` draws from ``config`` (default ``CourseConfig()``). ``"hard"`` takes the family
    ``HARD_FAMILIES[seed % len(HARD_FAMILIES)]`` and draws from its config (``config`` must then be None).
    """
    if suite not in SUITES:
        raise ValueError(f"make_course: suite must be one of {SUITES}, got {suite!r}")
    if seed < 0:
        raise ValueError(f"make_course: seed must be >= 0, got {seed}")
    if suite == "hard":
        if config is not None:
            raise ValueError("make_course: the hard suite draws from its families' configs; pass config=None")
        family = HARD_FAMILIES[seed % len(HARD_FAMILIES)]
        return replace(_draw_course(seed, family.config), family=family.name)
    return _draw_course(seed, config or CourseConfig())


def _draw_course(seed: int, cfg: CourseConfig) -> Course:
    rng = np.random.default_rng(seed)
    path = PresetPath((0.0, 0.0), (0.0, cfg.length_m), cfg.altitude_m)
    obstacles: list[Obstacle] = []
    placed: list[Footprint] = []
    if rng.random() < cfg.wall_probability:
        obstacles.append(_draw_wall(path, rng, cfg))
        placed.append(footprint_of(obstacles[-1]))
    n = int(rng.integers(cfg.n_obstacles[0], cfg.n_obstacles[1] + 1))
    weights = np.asarray(cfg.kind_weights, np.float64) / np.sum(cfg.kind_weights)
    lo, hi = cfg.start_clear_m, cfg.length_m - cfg.goal_clear_m
    n_on_path = int(round(cfg.on_path_fraction * n))
    for i in range(n):
        shape = _round_obstacle(str(rng.choice(cfg.kinds, p=weights)), rng)
        band = cfg.near_path_m if i < n_on_path else cfg.half_width_m
        # Candidates are drawn in one batch; the first admissible one is kept (none: the obstacle is left out).
        centres = path.point_at(rng.uniform(lo, hi, cfg.placement_tries), rng.uniform(-band, band, cfg.placement_tries))
        for c in centres:
            fp = Footprint(shape.kind, (float(c[0]), float(c[1])), (float(c[0]), float(c[1])), shape.footprint_radius)
            if _admissible(fp, placed, path, cfg):
                obstacles.append(replace(shape, x=fp.a[0], z=fp.a[1]))
                placed.append(fp)
                break
    return Course(seed, path, tuple(obstacles), tuple(placed), cfg)


@dataclass(frozen=True)
class CourseFamily:
    """A kind of hard course: its name and the config its courses are drawn from."""

    name: str
    config: CourseConfig


# "clutter": 24-30 round obstacles of the standard kinds on a 30 m path, in a band 3.5 m either side,
# 60 % of them within 1.2 m of the path, 1.4 m apart surface to surface (the drone's 0.6 m body fits
# through every gap; a 1.6 m corridor clear for 10 m rarely exists). docs/flight.md ("The hard suite")
# says why the centre depth alone fails there, and which families were tried and dropped.
_CLUTTER = CourseConfig(
    length_m=30.0,
    n_obstacles=(24, 30),
    on_path_fraction=0.6,
    near_path_m=1.2,
    half_width_m=3.5,
    wall_probability=0.0,
    min_gap_m=1.4,
    start_clear_m=6.0,
    placement_tries=400,
)
HARD_FAMILIES: tuple[CourseFamily, ...] = (CourseFamily("clutter", _CLUTTER),)


def course_from_obstacles(path: PresetPath, obstacles: Sequence[Obstacle], seed: int = 0) -> Course:
    """A hand-made course (tests, demonstrations): the obstacles as given, their footprints derived."""
    return Course(seed, path, tuple(obstacles), tuple(footprint_of(ob) for ob in obstacles))


def empty_course(length_m: float = 20.0, altitude_m: float = 2.0) -> Course:
    """A course with nothing in it: the drone should fly straight to the goal."""
    return course_from_obstacles(PresetPath((0.0, 0.0), (0.0, length_m), altitude_m), ())
