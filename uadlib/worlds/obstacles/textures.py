"""Surface textures and shading of the obstacle world (:mod:`uadlib.worlds.obstacles`).

Every texture is a function of a point's coordinates on its surface, in metres (``s`` around or
along, ``t`` up), so the left and the right camera see the same pattern on the same surface point
and stereo matching finds the true disparity.

The pattern is one periodic noise tile with a 1/k amplitude spectrum ("pink": every octave carries
the same contrast, so a surface looks equally detailed at 1 m and at 15 m) stored as a pyramid of
band-limited levels. Level ``L`` keeps only the frequencies below 0.5 cycles per level-``L`` texel,
cut off with a cosine taper, and is computed exactly from the tile's spectrum (no resampling). A
pixel reads the two levels whose texel brackets its footprint on the surface and blends them
(trilinear mip-mapping), so the texture frequency stays at or below about half a cycle per pixel at
every distance: no aliasing far away, full detail close up. Each pixel samples the tile twice: the
``detail`` pattern at the surface scale and a ``macro`` pattern :data:`MACRO_SCALE` times larger
(stains, patches, soil among grass).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

TILE_SIZE = 1024  # texels per side of the noise tile at level 0
TEXEL_M = 0.002  # surface metres per level-0 texel
TILE_PERIOD_M = TILE_SIZE * TEXEL_M  # the detail pattern repeats every 2.048 m
MACRO_SCALE = 8  # the macro pattern is the tile scaled up 8 times (integer: wrapped surfaces stay seamless)
LEVEL_BIAS = 0.5  # mip level offset: a level's finest frequencies land at <= ~0.5 cycles per pixel
MIN_COSINE = 0.1  # grazing-angle limit of the footprint stretch 1/cos(incidence)
_LOWEST_CYCLES = 4.0  # cycles per tile below which the spectrum rolls off
_TILE_SEED = 20240613  # the tile is fixed: the world looks the same in every run
_REMAP_COLUMNS = 1024  # cv2.remap wants maps under 32767 per side: scattered points go in rows of this width


@dataclass(frozen=True)
class Material:
    """How a surface turns the two noise samples into an albedo.

    Attributes:
        detail: relative albedo variation from the fine pattern (per unit of noise, which has unit
            standard deviation at full resolution).
        macro: relative albedo variation from the large-scale pattern.
        mix: how strongly the large-scale pattern blends the second colour in (0: never).
        stretch: scale of the ``t`` (upward) coordinate; below 1 stretches the pattern vertically
            (bark furrows, hair strands).
    """

    detail: float
    macro: float
    mix: float = 0.0
    stretch: float = 1.0


MATERIALS: dict[str, Material] = {
    "grass": Material(detail=0.4, macro=0.15, mix=0.7),  # ground: grass blended with soil patches
    "bark": Material(detail=0.55, macro=0.25, mix=0.3, stretch=0.25),
    "foliage": Material(detail=0.6, macro=0.15, mix=0.4),
    "metal": Material(detail=0.22, macro=0.2, mix=0.5),  # painted poles with wear
    "cloth": Material(detail=0.35, macro=0.15, mix=0.2),
    "skin": Material(detail=0.12, macro=0.08),
    "hair": Material(detail=0.5, macro=0.1, stretch=0.3),
    "paint": Material(detail=0.12, macro=0.08, mix=0.15),  # car paint with a little dirt
    "glass": Material(detail=0.08, macro=0.1, mix=0.2),  # dark glass with blurry reflections
    "rubber": Material(detail=0.25, macro=0.1),
    "concrete": Material(detail=0.28, macro=0.1, mix=0.25),
}
MATERIAL_NAMES = tuple(MATERIALS)
MATERIAL_IDS = {name: i for i, name in enumerate(MATERIAL_NAMES)}
_INV_TEXEL = (1.0 / (TEXEL_M * 2.0 ** np.arange(32))).astype(np.float32)  # by pyramid level
_TABLE = np.array([[m.detail, m.macro, m.mix, m.stretch] for m in MATERIALS.values()], np.float32)


def _taper(k: np.ndarray) -> np.ndarray:
    """Low-pass in cycles per texel: 1 below 0.25, cosine-squared down to 0 at 0.5 (band limit)."""
    x = np.clip((k - 0.25) / 0.25, 0.0, 1.0)
    return np.cos(0.5 * np.pi * x) ** 2


@functools.lru_cache(maxsize=1)
def noise_pyramid() -> tuple[np.ndarray, ...]:
    """The tile's levels, float32 ``(TILE_SIZE / 2**L,) * 2``; level 0 has unit standard deviation.

    Built once (about 0.3 s) from one random spectrum with a 1/k amplitude (rolled off below four
    cycles per tile; the macro pattern supplies the larger scales): level ``L`` is the
    inverse FFT of the spectrum's central block, tapered at its own Nyquist frequency.
    """
    n = TILE_SIZE
    rng = np.random.default_rng(_TILE_SEED)
    k = np.fft.fftfreq(n)  # cycles per level-0 texel
    radius = np.hypot(k[:, None], k[None, :])
    # 1/k, rolled off below 4 cycles per tile: the few lowest modes of a 1/k spectrum are its strongest
    # and would show as a plaid of axis-aligned stripes wherever the footprint leaves only them
    amplitude = (1.0 - np.exp(-((radius * n / _LOWEST_CYCLES) ** 2))) / np.maximum(radius, 1.0 / n)
    spectrum = amplitude * (rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n)))
    levels = []
    scale = None
    size = n
    while size >= 2:
        factor = n // size
        block = _central_block(spectrum, size) * _taper(_central_block(radius, size).real * factor)
        level = np.fft.ifft2(block).real * (size / n) ** 2
        if scale is None:
            scale = 1.0 / level.std()
        levels.append((level * scale).astype(np.float32))
        size //= 2
    return tuple(levels)


def _central_block(spectrum: np.ndarray, size: int) -> np.ndarray:
    """The ``size`` x ``size`` lowest frequencies of an FFT-ordered array, in FFT order."""
    n = spectrum.shape[0]
    half = size // 2
    rows = np.r_[0:half, n - half : n]
    return spectrum[np.ix_(rows, rows)]


def bilinear_points(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples (N,) of a float32 image at scattered pixel coordinates ``x, y`` (N,); 0 outside."""
    return _remap_points(image, x, y, cv2.BORDER_CONSTANT)


@functools.lru_cache(maxsize=1)
def _atlas() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All pyramid levels in one image, each with a one-texel wrapped border on its right and bottom
    (so bilinear reads across a level's edge see the periodic continuation): ``(atlas, x0, y0, size)``
    per level. One remap call then samples every pixel at its own level."""
    levels = noise_pyramid()
    sizes = np.array([lv.shape[0] for lv in levels])
    x0 = np.zeros(len(levels), np.int64)
    y0 = np.zeros(len(levels), np.int64)
    x0[1:] = sizes[0] + 1  # level 0 on the left, the smaller ones stacked in a column beside it
    y0[1:] = np.concatenate([[0], np.cumsum(sizes[1:-1] + 1)])
    atlas = np.zeros((max(sizes[0] + 1, int(y0[-1] + sizes[-1] + 1)), sizes[0] + sizes[1] + 2), np.float32)
    for lv, level in enumerate(levels):
        n = sizes[lv]
        atlas[y0[lv] : y0[lv] + n + 1, x0[lv] : x0[lv] + n + 1] = np.pad(level, ((0, 1), (0, 1)), mode="wrap")
    atlas.flags.writeable = False
    return atlas, x0.astype(np.float32), y0.astype(np.float32), sizes.astype(np.float32)


def _remap_points(image: np.ndarray, x: np.ndarray, y: np.ndarray, border: int) -> np.ndarray:
    """Bilinear samples (N,) of ``image`` at float32 coordinates ``x, y`` (N,), via cv2.remap in rows."""
    n = x.size
    rows = -(-n // _REMAP_COLUMNS)
    mx = np.zeros(rows * _REMAP_COLUMNS, np.float32)
    my = np.zeros(rows * _REMAP_COLUMNS, np.float32)
    mx[:n] = x
    my[:n] = y
    shape = (rows, _REMAP_COLUMNS)
    out = cv2.remap(image, mx.reshape(shape), my.reshape(shape), cv2.INTER_LINEAR, borderMode=border, borderValue=0)
    return out.ravel()[:n]


def sample_noise(s: np.ndarray, t: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """The tile at surface coordinates ``s, t`` (metres), filtered to ``footprint`` (metres per pixel).

    All arrays are ``(N,)``; returns float32 ``(N,)``, zero mean, unit standard deviation where the
    footprint is fine and smaller where it averages detail away. Works in float32 (texel coordinates
    stay below ~1e5, where float32 resolves 1/100 texel).
    """
    atlas, x0, y0, sizes = _atlas()
    top = len(sizes) - 1
    level = np.log2(np.maximum(footprint, 1e-12).astype(np.float32) * np.float32(1.0 / TEXEL_M))
    level += np.float32(LEVEL_BIAS)
    np.clip(level, 0.0, float(top), out=level)
    lower = np.minimum(level.astype(np.int32), top - 1)
    frac = level - lower
    s32 = np.asarray(s, np.float32)
    t32 = np.asarray(t, np.float32)
    samples = []
    for lv in (lower, lower + 1):
        size = sizes[lv]
        inv_size = np.float32(1.0) / size
        inv_texel = _INV_TEXEL[lv]
        x = s32 * inv_texel
        y = t32 * inv_texel
        # periodic wrap; levels are powers of two in size, so this floor form is exact enough and ~10x
        # faster than np.remainder
        x -= np.floor(x * inv_size) * size
        y -= np.floor(y * inv_size) * size
        x += x0[lv]
        y += y0[lv]
        samples.append(_remap_points(atlas, x, y, cv2.BORDER_CONSTANT))
    a, b = samples
    b -= a
    b *= frac
    b += a
    return b


def groove_shade(coord: np.ndarray, positions: np.ndarray, width: float, footprint: np.ndarray) -> np.ndarray:
    """Fraction of each pixel covered by dark grooves (panel gaps, joints), box-filtered by the footprint.

    ``coord`` (N,) is the surface coordinate across the grooves, ``positions`` (G,) their centres,
    ``width`` their width, all in metres; returns (N,) float32 in [0, 1]. Filtering by the pixel's
    footprint keeps thin lines from flickering far away: a groove narrower than a pixel just greys it.
    Only the grooves on either side of a pixel count (grooves lie further apart than a pixel).
    """
    if positions.size == 0:
        return np.zeros(coord.shape, np.float32)
    grooves = np.sort(np.asarray(positions, np.float64))
    half_px = 0.5 * np.maximum(footprint, 1e-9)
    right = np.searchsorted(grooves, coord)
    before, after = np.maximum(right - 1, 0), np.minimum(right, grooves.size - 1)

    def overlap(g: np.ndarray) -> np.ndarray:
        lo = np.maximum(coord - half_px, g - width / 2)
        hi = np.minimum(coord + half_px, g + width / 2)
        return np.clip(hi - lo, 0.0, None)

    cover = overlap(grooves[before]) + np.where(after != before, overlap(grooves[after]), 0.0)
    return np.clip(cover / (2 * half_px), 0.0, 1.0).astype(np.float32)


def albedo(
    material: np.ndarray,
    s: np.ndarray,
    t: np.ndarray,
    footprint: np.ndarray,
    colour: np.ndarray,
    colour2: np.ndarray,
) -> np.ndarray:
    """Per-pixel BGR albedo (N, 3) float32 in 0..255 from material ids, surface coordinates and colours.

    ``colour`` and ``colour2`` (N, 3) are the surface's two colours; the large-scale pattern blends
    between them as much as the material's ``mix`` says, and both patterns modulate the brightness.
    """
    detail_amp, macro_amp, mix, stretch = (np.take(_TABLE[:, i], material) for i in range(4))
    s32 = np.asarray(s, np.float32)
    tt = np.asarray(t, np.float32) * stretch
    foot = np.asarray(footprint, np.float32)
    fine = sample_noise(s32, tt, foot)
    macro_shift = np.float32(0.37 * TILE_PERIOD_M), np.float32(0.71 * TILE_PERIOD_M)
    inv_macro = np.float32(1.0 / MACRO_SCALE)
    coarse = sample_noise(s32 * inv_macro + macro_shift[0], tt * inv_macro + macro_shift[1], foot * inv_macro)
    blend = np.clip(mix * coarse + np.float32(0.5), 0.0, 1.0)
    gain = np.clip(detail_amp * fine + macro_amp * coarse + np.float32(1.0), 0.15, 2.5)
    base = colour + (colour2 - colour) * blend[:, None]
    base *= gain[:, None]
    return base


def footprint_m(depth: np.ndarray, ray_norm: np.ndarray, cos_incidence: np.ndarray, focal_px: float) -> np.ndarray:
    """Surface metres covered by one pixel: range / focal, stretched by 1/cos(incidence) up to 1/MIN_COSINE.

    The stretch is the footprint's long axis, so the pattern is filtered for the worst direction
    (isotropic mip-mapping: surfaces seen at grazing angles blur a little more than they must).
    """
    return depth * ray_norm / focal_px / np.maximum(np.abs(cos_incidence), MIN_COSINE)


def lambert(
    albedo_bgr: np.ndarray,
    cos_sun: np.ndarray,
    normal_up: np.ndarray,
    lit: np.ndarray,
    sun: float,
    ambient: float,
) -> np.ndarray:
    """Lambert shading (N, 3): albedo times (sky light from above + sun light on the lit side).

    ``cos_sun`` (N,) is the cosine between the surface normal and the direction to the sun,
    ``normal_up`` (N,) the normal's upward component (surfaces facing up see more sky), ``lit``
    (N,) 1 where the sun reaches the point and 0 in shadow.
    """
    light = ambient * (0.75 + 0.25 * normal_up) + sun * np.clip(cos_sun, 0.0, None) * lit
    return albedo_bgr * light.astype(np.float32)[:, None]


def sky_colour(up: np.ndarray, zenith: np.ndarray, horizon: np.ndarray) -> np.ndarray:
    """Smooth sky (N, 3): ``horizon`` colour at the horizon to ``zenith`` overhead, by the ray's up component."""
    w = np.sqrt(np.clip(up, 0.0, 1.0)).astype(np.float32)[:, None]
    return horizon + (zenith - horizon) * w
