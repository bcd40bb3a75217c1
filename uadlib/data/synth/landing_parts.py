"""Top-down parts of the landing scenes: ground, roads, vehicles, landing patterns and decoys.

Shapes are defined in a local metric frame (x forward along the heading, y to the right) and
placed with :func:`place`, so sizes follow the scene's pixels-per-metre scale.
"""

from __future__ import annotations

import numpy as np

from .common import Painter, mix, random_colour, scaled, value_noise


def place(local, cx: float, cy: float, heading: float, m: float) -> np.ndarray:
    """Local metric points (k, 2) -> image pixels: rotate by ``heading``, scale by ``m``, shift."""
    pts = np.asarray(local, np.float64).reshape(-1, 2)
    c, s = np.cos(heading), np.sin(heading)
    x = pts[:, 0] * c - pts[:, 1] * s
    y = pts[:, 0] * s + pts[:, 1] * c
    return np.stack((cx + m * x, cy + m * y), 1)


def rect(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def chamfered(length: float, width: float, cut: float) -> list[tuple[float, float]]:
    """A centred length x width rectangle with its corners cut by ``cut`` (a car body outline)."""
    a, b = length / 2, width / 2
    return [
        (a - cut, -b),
        (a, -b + cut),
        (a, b - cut),
        (a - cut, b),
        (-a + cut, b),
        (-a, b - cut),
        (-a, -b + cut),
        (-a + cut, -b),
    ]


def ground(rng: np.random.Generator, h: int, w: int, m: float) -> np.ndarray:
    """Asphalt, grass, concrete or dirt, textured at the scene's metric scale (float32 BGR)."""
    kind = rng.integers(4)
    if kind == 0:
        base = random_colour(rng, (0.0, 0.12), (0.25, 0.55))
    elif kind == 1:
        base = random_colour(rng, (0.3, 0.7), (0.3, 0.6)) * 0.3 + np.array([60, 130, 70], np.float32) * 0.7
    elif kind == 2:
        base = random_colour(rng, (0.0, 0.15), (0.55, 0.85))
    else:
        base = np.array([80, 120, 150], np.float32) * rng.uniform(0.6, 1.2)
    fine = value_noise(rng, (h, w), cell=max(1.5, 0.25 * m), octaves=2) - 0.5
    coarse = value_noise(rng, (h, w), cell=max(4.0, 6 * m), octaves=2) - 0.5
    gain = 1 + rng.uniform(0.15, 0.5) * fine + rng.uniform(0.1, 0.5) * coarse
    return base[None, None, :] * gain[..., None]


def road(rng: np.random.Generator, p: Painter, h: int, w: int, m: float) -> tuple[float, float, float, float]:
    """A straight road band with edge lines and dashed lanes; returns (cx, cy, heading, width m)."""
    heading = rng.uniform(0, np.pi)
    cx, cy = rng.uniform(0.2, 0.8) * w, rng.uniform(0.2, 0.8) * h
    width = rng.uniform(6.0, 12.0)
    reach = 2.0 * max(h, w) / m
    asphalt = random_colour(rng, (0.0, 0.1), (0.2, 0.45))
    p.poly(place(rect(-reach, -width / 2, reach, width / 2), cx, cy, heading, m), scaled(asphalt, 1.0))
    paint = scaled(random_colour(rng, (0.0, 0.3), (0.75, 1.0)), 1.0)
    for side in (-1, 1):
        y = side * (width / 2 - 0.3)
        p.poly(place(rect(-reach, y - 0.07, reach, y + 0.07), cx, cy, heading, m), paint)
    for x in np.arange(-reach, reach, 9.0):
        p.poly(place(rect(x, -0.07, x + 3.0, 0.07), cx, cy, heading, m), paint)
    return cx, cy, heading, width


def clutter(rng: np.random.Generator, p: Painter, h: int, w: int, m: float) -> None:
    """Tree crowns, manholes, stains and cast shadows: unlabelled top-down distractors."""
    for _ in range(rng.integers(0, 6)):
        x, y = rng.uniform(0, w), rng.uniform(0, h)
        kind = rng.integers(3)
        if kind == 0:  # tree crown seen from above
            col = random_colour(rng, (0.3, 0.9), (0.15, 0.6))
            r = rng.uniform(1.5, 4.0) * m
            for _ in range(6):
                d = rng.uniform(0, 0.5 * r, 2)
                p.ellipse(
                    (x + d[0], y + d[1]), (r * 0.6, r * 0.55), rng.uniform(0, 180), scaled(col, rng.uniform(0.8, 1.2))
                )
        elif kind == 1:  # manhole / stain
            p.ellipse((x, y), (rng.uniform(0.3, 1.5) * m,) * 2, 0, scaled(random_colour(rng, (0, 0.3), (0.1, 0.6)), 1))
        else:  # a building's or tree's cast shadow
            pts = np.array([(x, y)]) + rng.uniform(-1, 1, (5, 2)) * rng.uniform(3, 10) * m
            p.shade_poly(pts, rng.uniform(0.5, 0.8))


def draw_vehicle(
    rng: np.random.Generator,
    p: Painter,
    cx: float,
    cy: float,
    heading: float,
    m: float,
    length: float,
    width: float,
    kind: int,
    sun: np.ndarray,
    shadow: float,
) -> None:
    """Car (0), pickup (1) or van / truck (2) seen from above, with its cast shadow.

    ``sun`` is the shadow's offset in metres and ``shadow`` the brightness left inside it.
    """
    body = chamfered(length, width, 0.14 * width)
    p.shade_poly(place(body, cx + sun[0] * m, cy + sun[1] * m, heading, m), shadow)
    body_c = random_colour(rng, (0.0, 1.0), (0.2, 1.0))
    glass = scaled(random_colour(rng, (0.0, 0.4), (0.05, 0.3)), 1.0)
    a, b = length / 2, width / 2
    p.poly(place(body, cx, cy, heading, m), scaled(body_c, 1.0))
    if kind == 0:
        p.poly(
            place(
                [(0.3 * a, -0.85 * b), (0.55 * a, -0.75 * b), (0.55 * a, 0.75 * b), (0.3 * a, 0.85 * b)],
                cx,
                cy,
                heading,
                m,
            ),
            glass,
        )  # windscreen
        p.poly(place(rect(-0.45 * a, -0.8 * b, 0.3 * a, 0.8 * b), cx, cy, heading, m), scaled(body_c, 0.9))
        p.poly(place(rect(-0.62 * a, -0.75 * b, -0.45 * a, 0.75 * b), cx, cy, heading, m), glass)
    elif kind == 1:
        p.poly(place(rect(0.15 * a, -0.85 * b, 0.4 * a, 0.85 * b), cx, cy, heading, m), glass)
        p.poly(place(rect(-0.9 * a, -0.82 * b, -0.05 * a, 0.82 * b), cx, cy, heading, m), scaled(body_c, 0.55))
    else:
        p.poly(place(rect(0.62 * a, -0.85 * b, 0.8 * a, 0.85 * b), cx, cy, heading, m), glass)
        p.poly(place(rect(-0.95 * a, -0.9 * b, 0.6 * a, 0.9 * b), cx, cy, heading, m), scaled(body_c, 1.08))
    lamp = scaled(random_colour(rng, (0.0, 0.5), (0.7, 1.0)), 1.0)
    for side in (-1, 1):
        p.poly(place(rect(0.92 * a, side * 0.8 * b - 0.1, 0.99 * a, side * 0.5 * b), cx, cy, heading, m), lamp)


def _square(half: float, off=(0.0, 0.0)) -> list[tuple[float, float]]:
    return rect(off[0] - half, off[1] - half, off[0] + half, off[1] + half)


def draw_board(
    rng: np.random.Generator, p: Painter, cx: float, cy: float, heading: float, m: float, design: int, ink, paper
) -> None:
    """A 1 m board carrying a 0.5 m pattern. Design 0 is the landing mark; 1-4 are decoys.

    The mark: a white square with a black frame, a black inner square holding a small white
    marker towards one corner, and a small black square in one outer corner (both break the
    square's symmetry, so its orientation can be read).
    """
    board = scaled(mix(random_colour(rng, (0.0, 0.4), (0.5, 0.95)), paper, 0.3), 1.0)
    p.poly(place(_square(0.5), cx, cy, heading, m), board)
    p.poly(place(_square(0.25), cx, cy, heading, m), paper)
    if design == 0:
        p.poly(place(_square(0.25), cx, cy, heading, m), ink)
        p.poly(place(_square(0.215), cx, cy, heading, m), paper)
        p.poly(place(_square(0.125), cx, cy, heading, m), ink)
        p.poly(place(_square(0.04, (0.06, -0.06)), cx, cy, heading, m), paper)
        p.poly(place(_square(0.03, (-0.18, 0.18)), cx, cy, heading, m), ink)
    elif design == 1:  # concentric rings
        centre = tuple(place([(0, 0)], cx, cy, heading, m)[0])
        for r, col in ((0.23, ink), (0.17, paper), (0.11, ink), (0.05, paper)):
            p.ellipse(centre, (r * m, r * m), 0, col)
    elif design == 2:  # the letter H
        for pts in (rect(-0.18, -0.2, -0.1, 0.2), rect(0.1, -0.2, 0.18, 0.2), rect(-0.1, -0.04, 0.1, 0.04)):
            p.poly(place(pts, cx, cy, heading, m), ink)
    elif design == 3:  # 2 x 2 checkerboard
        for off in ((-0.125, -0.125), (0.125, 0.125)):
            p.poly(place(_square(0.125, off), cx, cy, heading, m), ink)
    else:  # a cross
        for pts in (rect(-0.22, -0.05, 0.22, 0.05), rect(-0.05, -0.22, 0.05, 0.22)):
            p.poly(place(pts, cx, cy, heading, m), ink)
