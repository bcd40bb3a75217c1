"""The four obstacle kinds of the UAD data set, drawn from primitives at perspective scale.

Each ``draw_*`` puts one object standing at ground point ``(x, row)`` with ``m`` pixels per metre,
painting the image and the instance id map together. Sizes are metric (a pole 5-12 m, a tree
3-15 m, a car 1.4-2.3 m high, a person 1.5-1.9 m) and the variants follow what paper 000 lists:
different kinds of trees and poles, cars of different sizes, people in different postures.
Colours are drawn per part from the full hue circle for every class alike, so colour carries no
class information and a detector has to learn shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .common import Painter, random_colour


@dataclass
class Style:
    """Per-instance lighting: brightness, the sunlit side, haze colour and amount."""

    light: float
    side: float  # +1: lit from the right, -1: from the left
    haze: np.ndarray
    haze_t: float

    def c(self, colour, f: float = 1.0) -> tuple[float, ...]:
        """``colour`` lit by this instance's light times ``f`` and fogged by its haze."""
        k, t = self.light * f * (1 - self.haze_t), self.haze_t
        return tuple(min(255.0, max(0.0, float(c) * k + float(hz) * t)) for c, hz in zip(colour, self.haze))


def draw_pole(p: Painter, rng: np.random.Generator, inst: int, x: float, row: float, m: float, st: Style) -> None:
    """Utility pole, street lamp, sign post or plain mast: a thin tapered shaft plus fittings."""
    height = rng.uniform(5, 12) * m
    wb = max(1.3, rng.uniform(0.15, 0.4) * m)
    xt = x + rng.uniform(-0.04, 0.04) * height
    top = row - height
    col = random_colour(rng, (0.0, 0.7), (0.2, 0.95))
    p.quad_strip(x, row, xt, top, wb, wb * 0.7, st.c(col), inst)
    if wb > 3:  # cylindrical shading: a lit strip on the sun side
        p.quad_strip(
            x + st.side * wb * 0.22, row, xt + st.side * wb * 0.16, top, wb * 0.3, wb * 0.2, st.c(col, 1.35), inst
        )
    kind = rng.integers(4)
    thick = max(1.0, 0.12 * m)
    if kind == 1:  # utility pole: one or two cross-arms with insulators
        for k in range(int(rng.integers(1, 3))):
            y = top + height * (0.05 + 0.07 * k)
            arm = rng.uniform(0.7, 1.6) * m
            p.line((xt - arm, y), (xt + arm, y), thick, st.c(col, 0.8), inst)
            for dx in (-0.8 * arm, 0.8 * arm):
                p.ellipse((xt + dx, y - thick), (thick * 0.8, thick * 1.4), 0, st.c(col, 1.2), inst)
    elif kind == 2:  # street lamp: an arm reaching over the road and a lamp head
        reach = st.side * rng.uniform(1.0, 2.5) * m
        end = (xt + reach, top + 0.25 * m)
        p.line((xt, top), end, max(1.0, wb * 0.6), st.c(col), inst)
        p.ellipse(end, (max(1.0, 0.35 * m), max(1.0, 0.15 * m)), 0, st.c(random_colour(rng), 1.0), inst)
    elif kind == 3:  # sign post: a plate at 2-3 m
        pw, ph = rng.uniform(0.5, 1.0) * m, rng.uniform(0.4, 0.9) * m
        yc = row - rng.uniform(2.0, 3.0) * m
        xc = x + (xt - x) * (row - yc) / height
        p.poly(
            [(xc - pw / 2, yc - ph), (xc + pw / 2, yc - ph), (xc + pw / 2, yc), (xc - pw / 2, yc)],
            st.c(random_colour(rng)),
            inst,
        )


def _crown_blobs(p, rng, inst, cx, cy, r, col, st):
    for _ in range(int(rng.integers(5, 11))):
        a = rng.uniform(0, 2 * np.pi)
        d = rng.uniform(0, 0.6) * r
        bx, by = cx + np.cos(a) * d * 1.1, cy + np.sin(a) * d * 0.9
        shade = 1.0 + 0.25 * st.side * (bx - cx) / r + rng.uniform(-0.15, 0.15)
        br = r * rng.uniform(0.35, 0.6)
        p.ellipse((bx, by), (br * rng.uniform(0.9, 1.2), br), rng.uniform(0, 180), st.c(col, shade), inst)


def draw_tree(p: Painter, rng: np.random.Generator, inst: int, x: float, row: float, m: float, st: Style) -> None:
    """Broadleaf (blob crown), conifer (stacked triangles) or bare winter tree (branches)."""
    height = rng.uniform(3, 15) * m
    kind = rng.choice(3, p=[0.55, 0.3, 0.15])
    trunk_c = random_colour(rng, (0.0, 0.8), (0.15, 0.55))
    crown_c = random_colour(rng, (0.1, 0.9), (0.2, 0.9))
    tw = max(1.3, rng.uniform(0.025, 0.06) * height)
    lean = rng.uniform(-0.05, 0.05) * height
    if kind == 0:
        trunk_h = height * rng.uniform(0.3, 0.5)
        r = (height - trunk_h) * rng.uniform(0.5, 0.65)
        cx, cy = x + lean, row - height + r
        p.quad_strip(x, row, cx, cy, tw, tw * 0.6, st.c(trunk_c), inst)
        _crown_blobs(p, rng, inst, cx, cy, r, crown_c, st)
    elif kind == 1:
        trunk_h = height * rng.uniform(0.08, 0.2)
        p.quad_strip(x, row, x + lean * 0.3, row - trunk_h - 1, tw, tw * 0.8, st.c(trunk_c), inst)
        base_w = height * rng.uniform(0.25, 0.45)
        layers = int(rng.integers(3, 7))
        tip = (x + lean, row - height)
        for k in range(layers):
            t = k / layers
            yb = row - trunk_h - (height - trunk_h) * t * 0.85
            half = base_w / 2 * (1 - t * 0.75)
            xb = x + lean * (yb - row) / -height
            p.poly([(xb - half, yb), (xb + half, yb), tip], st.c(crown_c, 0.85 + 0.1 * k / layers), inst)
    else:
        trunk_h = height * rng.uniform(0.35, 0.55)
        top = (x + lean * 0.5, row - trunk_h)
        p.quad_strip(x, row, top[0], top[1], tw, tw * 0.7, st.c(trunk_c), inst)
        for _ in range(int(rng.integers(3, 7))):
            a = np.radians(rng.uniform(-70, 70)) - np.pi / 2
            length = (height - trunk_h) * rng.uniform(0.6, 1.0)
            end = (top[0] + np.cos(a) * length * 0.7, top[1] + np.sin(a) * length)
            p.line(top, end, max(1.0, tw * 0.45), st.c(trunk_c), inst)
            for _ in range(2):
                b = a + np.radians(rng.uniform(-35, 35))
                mid = (top[0] + (end[0] - top[0]) * 0.6, top[1] + (end[1] - top[1]) * 0.6)
                tip = (mid[0] + np.cos(b) * length * 0.35, mid[1] + np.sin(b) * length * 0.4)
                p.line(mid, tip, max(1.0, tw * 0.25), st.c(trunk_c), inst)


def _wheel(p, inst, centre, r, st, rim_c):
    p.ellipse(centre, (r, r), 0, st.c(np.array([30, 30, 30], np.float32)), inst)
    if r > 2.5:
        p.ellipse(centre, (r * 0.5, r * 0.5), 0, st.c(rim_c, 0.9), inst)


def draw_car(p: Painter, rng: np.random.Generator, inst: int, x: float, row: float, m: float, st: Style) -> None:
    """A car, SUV or van seen from the side, front / back, or obliquely."""
    tall = rng.random() < 0.3
    hc = rng.uniform(1.8, 2.3) * m if tall else rng.uniform(1.4, 1.7) * m
    length, width = rng.uniform(3.8, 5.0) * m, rng.uniform(1.65, 1.9) * m
    body_c, glass_c = random_colour(rng, (0.0, 1.0), (0.2, 1.0)), random_colour(rng, (0.0, 0.5), (0.05, 0.35))
    r = rng.uniform(0.28, 0.36) * m
    belt = row - hc * rng.uniform(0.5, 0.6)
    view = rng.choice(3, p=[0.45, 0.3, 0.25])
    if view == 1:  # front / back: a box, windscreen, lights, tyres under the corners
        x0, x1 = x - width / 2, x + width / 2
        for tx in (x0 + 0.04 * width, x1 - 0.16 * width):
            p.poly(
                [(tx, row), (tx + 0.12 * width, row), (tx + 0.12 * width, row - r), (tx, row - r)],
                st.c(np.array([30, 30, 30], np.float32)),
                inst,
            )
        p.poly([(x0, row - 0.6 * r), (x1, row - 0.6 * r), (x1, belt), (x0, belt)], st.c(body_c), inst)
        inset = width * rng.uniform(0.06, 0.14)
        p.poly(
            [(x0 + inset * 0.3, belt), (x1 - inset * 0.3, belt), (x1 - inset, row - hc), (x0 + inset, row - hc)],
            st.c(body_c, 0.95),
            inst,
        )
        p.poly(
            [
                (x0 + inset * 0.6, belt - 0.05 * hc),
                (x1 - inset * 0.6, belt - 0.05 * hc),
                (x1 - inset * 1.2, row - hc * 0.93),
                (x0 + inset * 1.2, row - hc * 0.93),
            ],
            st.c(glass_c),
            inst,
        )
        lamp = random_colour(rng, (0.0, 0.6), (0.6, 1.0))
        for lx in (x0 + 0.12 * width, x1 - 0.12 * width):
            p.ellipse((lx, belt + 0.12 * hc), (0.08 * width, 0.05 * hc), 0, st.c(lamp, 1.1), inst)
        return
    seen = length if view == 0 else length * rng.uniform(0.55, 0.8)
    d = 1.0 if rng.random() < 0.5 else -1.0  # which way the car faces
    x0, x1 = x - seen / 2, x + seen / 2
    cab_front = x + d * seen * rng.uniform(0.05, 0.3) if not tall else x + d * seen * 0.38
    cab_back = x - d * seen * rng.uniform(0.25, 0.45)
    p.poly(
        [
            (x0, row - 0.7 * r),
            (x1, row - 0.7 * r),
            (x1, belt + 0.1 * hc),
            (x1 - 0.05 * seen * d, belt),
            (x0 + 0.05 * seen * d, belt),
            (x0, belt + 0.1 * hc),
        ],
        st.c(body_c),
        inst,
    )
    p.poly(
        [
            (cab_back - d * 0.08 * seen, belt),
            (cab_front + d * 0.12 * seen, belt),
            (cab_front, row - hc),
            (cab_back, row - hc),
        ],
        st.c(body_c, 0.97),
        inst,
    )
    p.poly(
        [
            (cab_back - d * 0.04 * seen, belt - 0.04 * hc),
            (cab_front + d * 0.07 * seen, belt - 0.04 * hc),
            (cab_front - d * 0.02 * seen, row - hc * 0.94),
            (cab_back + d * 0.02 * seen, row - hc * 0.94),
        ],
        st.c(glass_c),
        inst,
    )
    p.line(
        ((cab_front + cab_back) / 2, belt),
        ((cab_front + cab_back) / 2, row - hc),
        max(1.0, 0.03 * seen),
        st.c(body_c, 0.9),
        inst,
    )
    rim_c = random_colour(rng, (0.0, 0.3), (0.5, 1.0))
    for wx in (x0 + 0.2 * seen, x1 - 0.2 * seen):
        _wheel(p, inst, (wx, row - r), r, st, rim_c)
    if view == 2:  # oblique: the front or back face attached to one end
        fw = width * rng.uniform(0.4, 0.7)
        xe = x1 if d > 0 else x0
        p.poly(
            [(xe, row - 0.7 * r), (xe + d * fw, row - 0.9 * r), (xe + d * fw, belt - 0.05 * hc), (xe, belt)],
            st.c(body_c, 0.8),
            inst,
        )


def draw_person(p: Painter, rng: np.random.Generator, inst: int, x: float, row: float, m: float, st: Style) -> None:
    """A standing or walking person with random clothing colours and arm / leg poses."""
    height = rng.uniform(1.5, 1.9) * m
    lean = rng.uniform(-0.04, 0.04) * height
    skin, shirt, legs = (random_colour(rng) for _ in range(3))
    head_r = 0.065 * height
    sx, sy = x + lean, row - height + 2.3 * head_r  # shoulder centre
    hx, hy = x + lean * 0.5, row - 0.48 * height  # hip centre
    limb = max(1.0, 0.075 * height)
    stride = rng.uniform(-0.14, 0.14) * height if rng.random() < 0.7 else 0.0
    for side in (-1, 1):
        foot = (hx + side * (0.05 * height + stride), row)
        p.line((hx + side * 0.045 * height, hy), foot, limb, st.c(legs, 1.0 + 0.1 * side * st.side), inst)
    p.quad_strip(sx, sy, hx, hy + 0.03 * height, 0.24 * height, 0.17 * height, st.c(shirt), inst)
    for side in (-1, 1):
        shoulder = (sx + side * 0.105 * height, sy + 0.02 * height)
        if rng.random() < 0.12:  # raised arm
            hand = (shoulder[0] + side * 0.08 * height, sy - 0.3 * height)
        else:
            swing = rng.uniform(-0.08, 0.12) * height
            hand = (shoulder[0] + side * (0.03 * height + max(swing, 0)), row - 0.45 * height - swing * 0.3)
        p.line(shoulder, hand, max(1.0, 0.06 * height), st.c(shirt, 0.9 + 0.1 * side * st.side), inst)
    p.ellipse((sx, row - height + head_r), (head_r * 0.9, head_r), 0, st.c(skin), inst)
    if rng.random() < 0.2:  # a backpack or bag
        bx = sx - 0.12 * height
        p.poly(
            [
                (bx, sy + 0.03 * height),
                (bx + 0.08 * height, sy + 0.03 * height),
                (bx + 0.08 * height, sy + 0.25 * height),
                (bx, sy + 0.25 * height),
            ],
            st.c(random_colour(rng)),
            inst,
        )


DRAWERS = (draw_pole, draw_tree, draw_car, draw_person)
CLASS_NAMES = ("pole", "tree", "car", "person")
# instance shares of the UAD training split (paper 000, Table 1: 3736 poles, 3683 trees,
# 1959 cars, 4146 persons)
CLASS_FREQ = np.array([3736, 3683, 1959, 4146], np.float64) / 13524
