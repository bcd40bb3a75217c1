"""Backgrounds of the UAV obstacle scenes: sky, distant terrain, buildings, ground, roads.

The camera looks forward from a low-flying UAV: a horizon row ``y_h`` (above the image when the
camera pitches down), the ground below it in perspective, the sky above. None of this is labelled;
buildings, hills, hedges and fences are there so that a detector cannot call every vertical
structure a pole or every blob a tree.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .common import Painter, mix, random_colour, scaled, value_noise, vertical_gradient

# sky palettes (zenith, horizon) in BGR: day, overcast, dusk; jittered per image
_SKIES = (
    ((200, 140, 70), (235, 210, 180)),
    ((170, 170, 165), (215, 215, 210)),
    ((150, 110, 110), (120, 170, 240)),
)


@dataclass
class Camera:
    """Horizon row, ground-plane scale and the road of a scene (pixel units)."""

    h: int
    w: int
    horizon: float  # row of the horizon; may be negative (looking down)
    cam_height: float  # metres above the ground
    haze: np.ndarray  # haze colour (BGR float)
    haze_strength: float
    road: tuple[float, float, float] | None = None  # vanishing x, half width at the bottom row, tilt

    def ground_row(self, u: float) -> float:
        """Ground contact row for a depth fraction ``u`` in (0, 1]: small u is far (near the horizon)."""
        top = max(self.horizon + 1.5, 0.0)
        return top + (self.h * 1.08 - top) * u

    def metres_to_px(self, row: float) -> float:
        """Pixels per metre at ground row ``row`` (pinhole camera: proportional to row - horizon)."""
        return max(row - self.horizon, 0.5) / self.cam_height

    def haze_at(self, row: float) -> float:
        """Fraction of haze colour mixed into an object standing at ``row`` (distance fog)."""
        dist = self.h / max(row - self.horizon, 1.0)  # ~ depth in units of the image height
        return float(self.haze_strength * (1 - np.exp(-dist / 6.0)))


def _sky(rng: np.random.Generator, h: int, w: int, horizon: float) -> np.ndarray:
    zen, hor = (np.array(c, np.float32) for c in _SKIES[rng.integers(len(_SKIES))])
    jitter = rng.uniform(0.8, 1.15, 3).astype(np.float32)
    rows = int(np.clip(np.ceil(horizon), 1, h))
    sky = np.broadcast_to(vertical_gradient(rows, zen * jitter, hor * jitter), (rows, w, 3))
    if rng.random() < 0.7:  # clouds: thresholded smooth noise, brighter than the sky
        n = value_noise(rng, (rows, w), cell=rng.uniform(0.15, 0.5) * w, octaves=3)
        cover = rng.uniform(0.35, 0.75)
        alpha = np.clip((n - cover) / (1 - cover) * 2.5, 0, 1)[..., None]
        cloud = np.array(scaled(hor, rng.uniform(0.95, 1.15)), np.float32)
        sky = sky * (1 - alpha) + cloud * alpha
    return sky


def _ground_colour(rng: np.random.Generator) -> np.ndarray:
    kind = rng.integers(4)
    if kind == 0:  # grass
        return random_colour(rng, (0.35, 0.8), (0.3, 0.65)) * 0.3 + np.array([60, 140, 80], np.float32) * 0.7
    if kind == 1:  # dry field / dirt
        return np.array([90, 140, 170], np.float32) * rng.uniform(0.6, 1.1)
    if kind == 2:  # snow
        return np.array([235, 235, 230], np.float32) * rng.uniform(0.8, 1.0)
    return random_colour(rng, (0.0, 0.5), (0.25, 0.8))  # anything else


def _ground(rng: np.random.Generator, cam: Camera, img: np.ndarray) -> None:
    top = int(np.clip(np.floor(cam.horizon), 0, cam.h))
    rows = cam.h - top
    if rows <= 0:
        return
    base = _ground_colour(rng)
    far = mix(base, cam.haze, 0.5)
    g = vertical_gradient(rows, far, base * rng.uniform(0.8, 1.1))
    # texture contrast grows towards the camera, as ground detail resolves with proximity
    tex = value_noise(rng, (rows, cam.w), cell=rng.uniform(4, 16) * cam.w / 320, octaves=3) - 0.5
    fields = value_noise(rng, (rows, cam.w), cell=cam.w / rng.uniform(1.5, 4), octaves=1) - 0.5
    depth = np.linspace(0.3, 1.0, rows, dtype=np.float32)[:, None]
    img[top:] = g * (1 + rng.uniform(0.2, 0.6) * tex * depth + rng.uniform(0.1, 0.4) * fields)[..., None]


def _road(rng: np.random.Generator, cam: Camera, p: Painter) -> None:
    """A road converging at the horizon, with dashed lane markings shrinking with distance."""
    vx = rng.uniform(0.2, 0.8) * cam.w
    half = rng.uniform(0.2, 0.6) * cam.w
    tilt = rng.uniform(-0.5, 0.5) * cam.w
    cam.road = (vx, half, tilt)
    hy = max(cam.horizon, -cam.h)
    bottom = cam.h * 1.05
    asphalt = random_colour(rng, (0.0, 0.15), (0.2, 0.55))
    p.poly([(vx, hy), (vx, hy), (vx + tilt + half, bottom), (vx + tilt - half, bottom)], scaled(asphalt, 1.0))
    paint = scaled(mix(random_colour(rng, (0, 0.3), (0.8, 1.0)), asphalt, 0.2), 1.0)
    n_dash = 14
    t = np.linspace(0, 1, n_dash * 2 + 1) ** 2  # fraction from horizon to bottom (perspective)
    for k in range(1, n_dash * 2, 2):
        y0, y1 = hy + (bottom - hy) * t[k], hy + (bottom - hy) * t[k + 1]
        x0, x1 = vx + tilt * t[k], vx + tilt * t[k + 1]
        w0, w1 = 0.02 * half * t[k] + 0.3, 0.02 * half * t[k + 1] + 0.3
        p.quad_strip(x0, y0, x1, y1, w0, w1, paint)


def _skyline(rng: np.random.Generator, cam: Camera, p: Painter) -> None:
    """Hills, a hedge / forest band and buildings standing on the horizon (all unlabelled)."""
    h, w, y = cam.h, cam.w, cam.horizon
    if y <= 2:
        return
    if rng.random() < 0.6:  # hills: a smooth silhouette in a hazy colour
        xs = np.linspace(-5, w + 5, 9)
        ys = y - rng.uniform(0.0, 0.12, 9) * h
        col = scaled(mix(random_colour(rng, (0.1, 0.5), (0.3, 0.6)), cam.haze, 0.6), 1.0)
        p.poly([(-5, y + 1), *zip(xs, ys), (w + 5, y + 1)], col)
    if rng.random() < 0.5:  # hedge / forest edge: a bumpy band, no trunks
        xs = np.linspace(-5, w + 5, 40)
        ys = y - rng.uniform(0.01, 0.04) * h * (1 + value_noise(rng, (1, 40), 6, 1)[0])
        col = scaled(mix(random_colour(rng, (0.2, 0.7), (0.15, 0.45)), cam.haze, 0.35), 1.0)
        p.poly([(-5, y + 2), *zip(xs, ys), (w + 5, y + 2)], col)
    for _ in range(rng.integers(0, 5)):  # buildings with window grids
        bw, bh = rng.uniform(0.06, 0.25) * w, rng.uniform(0.04, 0.3) * h
        bx = rng.uniform(-0.1, 1.0) * w
        wall = mix(random_colour(rng, (0.0, 0.4), (0.3, 0.9)), cam.haze, 0.3)
        p.poly([(bx, y + 1), (bx, y - bh), (bx + bw, y - bh), (bx + bw, y + 1)], scaled(wall, 1.0))
        nx, ny = int(rng.integers(2, 7)), int(rng.integers(1, 6))
        win = scaled(wall, rng.uniform(0.4, 0.7))
        gx, gy = bw / (nx * 2 + 1), bh / (ny * 2 + 1)
        for i in range(nx):
            for j in range(ny):
                x0, y0 = bx + gx * (2 * i + 1), y - bh + gy * (2 * j + 1)
                p.poly([(x0, y0), (x0 + gx, y0), (x0 + gx, y0 + gy), (x0, y0 + gy)], win)


def _clutter(rng: np.random.Generator, cam: Camera, p: Painter) -> None:
    """Bushes, rocks and a fence on the ground: low, unlabelled shapes at perspective scale."""
    for _ in range(rng.integers(0, 8)):
        row = cam.ground_row(rng.random() ** 1.5)
        m = cam.metres_to_px(row)
        x = rng.uniform(0, cam.w)
        col = mix(random_colour(rng, (0.1, 0.8), (0.2, 0.8)), cam.haze, cam.haze_at(row))
        size = rng.uniform(0.3, 1.0) * m
        p.ellipse((x, row - size * 0.4), (size * rng.uniform(0.8, 1.8), size * 0.5), 0, scaled(col, 1.0))
    if rng.random() < 0.25:  # fence: rails on short posts receding towards the horizon
        row0, row1 = cam.ground_row(rng.uniform(0.05, 0.3)), cam.ground_row(rng.uniform(0.6, 1.0))
        x0, x1 = rng.uniform(0, cam.w), rng.uniform(0, cam.w)
        fence = scaled(random_colour(rng, (0.0, 0.5), (0.2, 0.8)), 1.0)
        for t in np.linspace(0, 1, int(rng.integers(6, 14))):
            row, x = row0 + (row1 - row0) * t, x0 + (x1 - x0) * t
            m = cam.metres_to_px(row)
            p.line((x, row), (x, row - 1.1 * m), max(1.0, 0.08 * m), fence)
        for rail in (0.5, 1.0):
            m0, m1 = cam.metres_to_px(row0), cam.metres_to_px(row1)
            p.line((x0, row0 - rail * m0), (x1, row1 - rail * m1), max(1.0, 0.04 * (m0 + m1)), fence)


def draw_background(rng: np.random.Generator, h: int, w: int) -> tuple[np.ndarray, Camera]:
    """Render sky, terrain, road and clutter; returns the uint8 image and the scene's camera."""
    horizon = rng.uniform(-0.15, 0.6) * h
    haze = np.array(scaled(random_colour(rng, (0.0, 0.2), (0.6, 0.95)), 1.0), np.float32)
    cam = Camera(h, w, horizon, rng.uniform(2.0, 8.0), haze, rng.uniform(0.1, 0.6))
    # sky and ground are smooth fields: render them at half resolution and upsample (4x fewer
    # float pixels; the upsampling also softens the horizon a little, as optics do)
    hh, hw = (h + 1) // 2, (w + 1) // 2
    half = Camera(hh, hw, horizon / 2, cam.cam_height, haze, cam.haze_strength)
    img_f: np.ndarray = np.zeros((hh, hw, 3), np.float32)
    if horizon > 0:
        sky = _sky(rng, hh, hw, half.horizon)
        img_f[: sky.shape[0]] = sky
    _ground(rng, half, img_f)
    img_f = cv2.resize(img_f, (w, h), interpolation=cv2.INTER_LINEAR)
    img = np.clip(img_f, 0, 255).astype(np.uint8)
    p = Painter(img, np.zeros((1, 1), np.uint8))  # background draws on the image only
    _skyline(rng, cam, p)
    if rng.random() < 0.55:
        _road(rng, cam, p)
    _clutter(rng, cam, p)
    return img, cam
