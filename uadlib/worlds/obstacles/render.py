"""The ray caster and shader of the obstacle world: stereo pairs with exact depth, instances and boxes.

Every pixel of each camera is ray-cast (pinhole, no distortion) against the ground and the
obstacles' primitives; the nearest hit wins, so occlusion is exact, the depth is the hit's Z in the
camera frame, and since the right image is cast from the right camera's own rays, a surface point's
disparity is exactly f·B/Z. Surfaces carry world-fixed, band-limited textures
(:mod:`uadlib.worlds.obstacles.textures`) and Lambert shading with cast shadows from the sun.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from uadlib.core.boxes import instance_boxes as tight_boxes
from uadlib.worlds.obstacles import textures as tex
from uadlib.worlds.obstacles.catalogue import Obstacle, obstacle_parts
from uadlib.worlds.obstacles.geometry import Part, intersect, surface_coordinates
from uadlib.worlds.obstacles.rig import Pose, StereoRig, pixel_rays
from uadlib.worlds.obstacles.scene import Environment

SKY, GROUND = -1, -2  # part ids of pixels that see no obstacle
_ORIGIN = Pose()  # the default pose: at the origin, 1.5 m up, level, looking along +Z
_DAYLIGHT = Environment()  # the default light, sky and ground
_NEAR = 1e-3  # near plane for projecting bounds (metres)


@dataclass(frozen=True)
class CameraView:
    """One camera's rendering.

    Attributes:
        image: (H, W, 3) uint8 BGR.
        depth: (H, W) float64 true Z-depth along this camera's optical axis (inf where sky).
        instance: (H, W) int32, 1 + index of the obstacle each pixel sees, 0 for ground and sky.
        full_pixels: (n_obstacles,) int64 pixels each obstacle would cover in this image if no other
            obstacle hid it (what is visible of it, over this, is how much of it is occluded).
    """

    image: np.ndarray
    depth: np.ndarray
    instance: np.ndarray
    full_pixels: np.ndarray


@dataclass(frozen=True)
class StereoFrame:
    """A rendered rectified stereo pair with exact ground truth for the left camera.

    ``boxes`` are xyxy in pixel-edge coordinates (a box around pixel columns 3..5 is ``x1 = 3, x2 = 6``),
    tight around the visible pixels of each obstacle that shows at least ``min_box_pixels`` pixels,
    clipped to the image; ``ranges`` is the minimum true depth over those pixels.
    """

    left: np.ndarray
    right: np.ndarray
    depth: np.ndarray
    instance: np.ndarray
    boxes: np.ndarray
    kinds: tuple[str, ...]
    indices: np.ndarray
    ranges: np.ndarray


@dataclass(frozen=True)
class _Placed:
    """A part placed in the world: its obstacle, the obstacle's yaw and position, and world-corner bounds."""

    part: Part
    obstacle: int
    cos_yaw: float
    sin_yaw: float
    base: np.ndarray
    corners: np.ndarray  # (8, 3) world corners of the local bounding box


_CORNER_BITS = np.array([[(k >> a) & 1 for a in range(3)] for k in range(8)], np.float64)  # corner k of a box


def _place(obstacles: Sequence[Obstacle]) -> list[_Placed]:
    """Every part of every obstacle with its world transform and world bounding-box corners, grouped by obstacle."""
    out = []
    bits = _CORNER_BITS
    for i, ob in enumerate(obstacles):
        c, s = math.cos(ob.yaw), math.sin(ob.yaw)
        base = np.array([ob.x, 0.0, ob.z])
        for part in obstacle_parts(ob):
            lo, hi = part.bounds()
            local = lo + bits * (hi - lo)
            world = np.stack([c * local[:, 0] + s * local[:, 2], local[:, 1], -s * local[:, 0] + c * local[:, 2]], 1)
            out.append(_Placed(part, i, c, s, base, world + base))
    return out


@dataclass(frozen=True)
class _Camera:
    """One camera of the rig placed in the world: camera-to-world ``rotation`` and optical ``centre``."""

    rig: StereoRig
    rotation: np.ndarray
    centre: np.ndarray

    @classmethod
    def of(cls, rig: StereoRig, pose: Pose, camera: str = "left") -> _Camera:
        rotation = pose.rotation
        return cls(rig, rotation, pose.centre + (rig.baseline_m * rotation[:, 0] if camera == "right" else 0.0))


@dataclass(frozen=True)
class _Traced:
    """The nearest hit of every pixel of one camera: world rays, depth, part id, face code, and the
    pixels each obstacle would cover with nothing in front of it."""

    rays: np.ndarray
    depth: np.ndarray
    part_id: np.ndarray
    face: np.ndarray
    full: np.ndarray


def _to_local(v: np.ndarray, c: float, s: float) -> np.ndarray:
    """Rotate world vectors (..., 3) into an obstacle's frame of yaw (cos c, sin s)."""
    out = np.empty_like(v)
    out[..., 0] = c * v[..., 0] - s * v[..., 2]
    out[..., 1] = v[..., 1]
    out[..., 2] = s * v[..., 0] + c * v[..., 2]
    return out


def _to_world(v: np.ndarray, c: float, s: float) -> np.ndarray:
    out = np.empty_like(v)
    out[..., 0] = c * v[..., 0] + s * v[..., 2]
    out[..., 1] = v[..., 1]
    out[..., 2] = -s * v[..., 0] + c * v[..., 2]
    return out


_EDGES = np.array([(a, a | (1 << k)) for a in range(8) for k in range(3) if not a & (1 << k)])


def _window(corners: np.ndarray, camera: _Camera):
    """Pixel window ``(r0, r1, c0, c1)`` holding the projection of a world box given by its 8 corners
    (``_place`` order), clipped at the near plane; None when it lies behind the camera or off-image."""
    rig = camera.rig
    cam = (corners - camera.centre) @ camera.rotation
    z = cam[:, 2]
    pts = [cam[z >= _NEAR]]
    za, zb = z[_EDGES[:, 0]], z[_EDGES[:, 1]]
    crossing = (za - _NEAR) * (zb - _NEAR) < 0
    if crossing.any():
        a, b = cam[_EDGES[crossing, 0]], cam[_EDGES[crossing, 1]]
        f = (_NEAR - za[crossing]) / (zb[crossing] - za[crossing])
        pts.append(a + f[:, None] * (b - a))
    front = np.concatenate(pts)
    if len(front) == 0:
        return None
    u = rig.fx * front[:, 0] / front[:, 2] + rig.cx
    v = rig.fy * front[:, 1] / front[:, 2] + rig.cy
    c0 = max(0, int(math.floor(u.min())) - 1)
    c1 = min(rig.width, int(math.ceil(u.max())) + 2)
    r0 = max(0, int(math.floor(v.min())) - 1)
    r1 = min(rig.height, int(math.ceil(v.max())) + 2)
    if c0 >= c1 or r0 >= r1:
        return None
    return r0, r1, c0, c1


def _trace(placed: list[_Placed], n_obstacles: int, camera: _Camera) -> _Traced:
    """Nearest hit of every pixel of ``camera`` among the ``placed`` parts of ``n_obstacles`` obstacles."""
    rig, centre = camera.rig, camera.centre
    h, w = rig.height, rig.width
    rays = rig.rays() @ camera.rotation.T
    if centre[1] > 0:
        down = rays[..., 1] < -1e-12
        with np.errstate(divide="ignore"):
            depth = np.where(down, -centre[1] / rays[..., 1], np.inf)
        part_id = np.where(down, GROUND, SKY).astype(np.int32)
    else:
        depth = np.full((h, w), np.inf)
        part_id = np.full((h, w), SKY, np.int32)
    face = np.zeros((h, w), np.int8)
    full = np.zeros(n_obstacles, np.int64)
    k = 0
    while k < len(placed):
        obstacle = placed[k].obstacle
        end = k
        while end < len(placed) and placed[end].obstacle == obstacle:
            end += 1
        windows = [_window(pl.corners, camera) for pl in placed[k:end]]
        live = [win for win in windows if win is not None]
        if live:
            R0, R1 = min(win[0] for win in live), max(win[1] for win in live)
            C0, C1 = min(win[2] for win in live), max(win[3] for win in live)
            covered = np.zeros((R1 - R0, C1 - C0), bool)
            for idx, win in zip(range(k, end), windows):
                if win is None:
                    continue
                pl = placed[idx]
                r0, r1, c0, c1 = win
                d_local = _to_local(rays[r0:r1, c0:c1], pl.cos_yaw, pl.sin_yaw)
                o_local = _to_local(centre - pl.base, pl.cos_yaw, pl.sin_yaw)
                t, f = intersect(pl.part, o_local, d_local)
                covered[r0 - R0 : r1 - R0, c0 - C0 : c1 - C0] |= np.isfinite(t)
                closer = t < depth[r0:r1, c0:c1]
                np.copyto(depth[r0:r1, c0:c1], t, where=closer)
                np.copyto(part_id[r0:r1, c0:c1], idx, where=closer)
                np.copyto(face[r0:r1, c0:c1], f, where=closer)
            full[obstacle] = int(np.count_nonzero(covered))
        k = end
    return _Traced(rays, depth, part_id, face, full)


def _part_tables(placed: list[_Placed], env: Environment) -> dict[str, np.ndarray]:
    """Per-part look (colours, material, texture scale and offsets) indexed by part id; the last two
    rows are the ground (id GROUND = -2) and the sky (id SKY = -1)."""
    g_off = np.random.default_rng([env.ground_seed, 3]).uniform(0, tex.MACRO_SCALE * tex.TILE_PERIOD_M, 2)
    parts = [pl.part for pl in placed]
    return {
        "colour": np.array([p.colour for p in parts] + [env.grass, env.grass], np.float32).reshape(-1, 3),
        "colour2": np.array([p.colour2 for p in parts] + [env.soil, env.soil], np.float32).reshape(-1, 3),
        "material": np.array([tex.MATERIAL_IDS[p.material] for p in parts] + [tex.MATERIAL_IDS["grass"]] * 2),
        "scale": np.array([p.scale for p in parts] + [1.0, 1.0]),
        "offset_s": np.array([p.offset[0] for p in parts] + [g_off[0]] * 2),
        "offset_t": np.array([p.offset[1] for p in parts] + [g_off[1]] * 2),
    }


def _shade_view(
    obstacles: Sequence[Obstacle], placed: list[_Placed], camera: _Camera, env: Environment, traced: _Traced
) -> np.ndarray:
    """(3, H * W) float32 BGR radiance planes of a view ``traced`` from ``camera``.

    Per-pixel quantities are kept as separate 1-D arrays per component: numpy gathers and scatters
    those several times faster than rows of an (N, 3) array.
    """
    rig, centre = camera.rig, camera.centre
    rays, depth, part_id = traced.rays, traced.depth, traced.part_id
    h, w = depth.shape
    ids = part_id.ravel()
    ray_norm = _ray_norms(rig)
    ray = [np.ascontiguousarray(rays[..., i]).ravel() for i in range(3)]
    image = np.empty((3, h * w), np.float32)
    sky = np.flatnonzero(ids == SKY)
    if sky.size:
        colour = tex.sky_colour(
            ray[1][sky] / ray_norm[sky], np.array(env.sky_zenith, np.float32), np.array(env.sky_horizon, np.float32)
        )
        for c in range(3):
            image[c, sky] = colour[:, c]
    hit = np.flatnonzero(ids != SKY)
    if hit.size == 0:
        return image
    n = hit.size
    slot = np.full(h * w, -1, np.int64)
    slot[hit] = np.arange(n)
    dist = depth.ravel()[hit]
    rx, ry, rz = (r[hit] for r in ray)
    px, py, pz = centre[0] + rx * dist, centre[1] + ry * dist, centre[2] + rz * dist
    # ground by default; each part overwrites the pixels it owns
    nx, ny, nz = np.zeros(n), np.ones(n), np.zeros(n)
    s_tex, t_tex = px.copy(), pz.copy()
    stretch = np.ones(n)
    grooved: list[tuple[int, np.ndarray, np.ndarray]] = []
    flat_face = traced.face.ravel()
    for idx, pl in enumerate(placed):
        win = _window(pl.corners, camera)
        if win is None:
            continue
        r0, r1, c0, c1 = win
        rows, cols = np.nonzero(part_id[r0:r1, c0:c1] == idx)
        if rows.size == 0:
            continue
        pix = (rows + r0) * w + cols + c0
        sl = slot[pix]
        world = np.stack([px[sl] - pl.base[0], py[sl], pz[sl] - pl.base[2]], axis=1)
        nrm, s, t, st, gr = surface_coordinates(pl.part, _to_local(world, pl.cos_yaw, pl.sin_yaw), flat_face[pix])
        nrm = _to_world(nrm, pl.cos_yaw, pl.sin_yaw)
        nx[sl], ny[sl], nz[sl] = nrm[:, 0], nrm[:, 1], nrm[:, 2]
        s_tex[sl], t_tex[sl], stretch[sl] = s, t, st
        if pl.part.grooves:
            on = np.isfinite(gr)
            grooved.append((idx, sl[on], gr[on]))
    table = _part_tables(placed, env)
    pid = ids[hit]
    norm = ray_norm[hit]
    cos_inc = (nx * rx + ny * ry + nz * rz) / norm
    foot = tex.footprint_m(dist, norm, cos_inc, rig.focal_px)
    scale = table["scale"][pid]
    alb = tex.albedo(
        table["material"][pid],
        s_tex * scale + table["offset_s"][pid],
        t_tex * scale + table["offset_t"][pid],
        foot * scale * stretch,
        np.take(table["colour"], pid, axis=0),
        np.take(table["colour2"], pid, axis=0),
    )
    for idx, sl, coord in grooved:
        cover = tex.groove_shade(coord, np.array(placed[idx].part.grooves), 0.012, foot[sl])
        alb[sl] *= (1.0 - 0.7 * cover)[:, None]
    sun_dir = env.sun_direction
    lit = np.ones(n, np.float32)
    ground = np.flatnonzero(pid == GROUND)
    if env.shadows and sun_dir[1] > 0.05 and ground.size:
        lit[ground] = _ground_lit(obstacles, env, rig, px[ground], pz[ground])
    cos_sun = nx * sun_dir[0] + ny * sun_dir[1] + nz * sun_dir[2]
    radiance = tex.lambert(alb, cos_sun, ny, lit, env.sun, env.ambient)
    for c in range(3):
        image[c, hit] = radiance[:, c]
    return image


@functools.lru_cache(maxsize=8)
def _ray_norm_cache(width: int, height: int, focal: float) -> np.ndarray:
    out = np.linalg.norm(pixel_rays(width, height, focal), axis=-1).ravel()
    out.flags.writeable = False
    return out


def _ray_norms(rig: StereoRig) -> np.ndarray:
    """(H * W,) lengths of the pixel rays (the same in every orientation)."""
    return _ray_norm_cache(int(rig.width), int(rig.height), float(rig.focal_px))


_SHADOW_CELLS = 250_000  # most cells of one obstacle's ground-shadow raster (coarser cells beyond)


@functools.lru_cache(maxsize=128)
def _ground_shadow(ob: Obstacle, sun: tuple[float, float, float], cell: float):
    """The obstacle's shadow on the ground as a world-fixed raster: ``(raster, x0, z0, cell)``.

    ``raster`` (float32, rows along Z, columns along X) is 1 where the sun ray from the ground cell
    centre hits the obstacle, softened by one cell (a penumbra); ``(x0, z0)`` is the centre of
    cell (0, 0). Both cameras and every frame of a flight sample the same raster, so the shadows
    are fixed to the ground like a texture.
    """
    sun_dir = np.array(sun)
    corners = np.concatenate([pl.corners for pl in _place([ob])])
    reach = corners - (corners[:, 1:2] / sun_dir[1]) * sun_dir
    both = np.concatenate([corners, reach])
    lo, hi = both[:, [0, 2]].min(0) - 2 * cell, both[:, [0, 2]].max(0) + 2 * cell
    cell = max(cell, math.sqrt(float(np.prod(hi - lo)) / _SHADOW_CELLS))
    nx, nz = int(math.ceil((hi[0] - lo[0]) / cell)) + 1, int(math.ceil((hi[1] - lo[1]) / cell)) + 1
    gx, gz = np.meshgrid(lo[0] + cell * np.arange(nx), lo[1] + cell * np.arange(nz))
    ground = np.stack([gx.ravel(), np.full(gx.size, 1e-4), gz.ravel()], axis=1)
    origin = ob.to_local(ground)
    direction = _to_local(sun_dir, math.cos(ob.yaw), math.sin(ob.yaw))
    blocked = np.zeros(len(ground), bool)
    for part in obstacle_parts(ob):
        t, _ = intersect(part, origin, np.broadcast_to(direction, origin.shape))
        blocked |= np.isfinite(t)
    raster = cv2.GaussianBlur(blocked.reshape(nz, nx).astype(np.float32), (0, 0), 0.7)
    raster.flags.writeable = False
    return raster, float(lo[0]), float(lo[1]), cell


def _ground_lit(obstacles: Sequence[Obstacle], env: Environment, rig: StereoRig, x: np.ndarray, z: np.ndarray):
    """(N,) float32 sunlight factor of ground points ``(x, 0, z)``: 1 in the sun, towards 0 in shadows."""
    lit = np.ones(len(x), np.float32)
    sun = tuple(float(v) for v in env.sun_direction)
    cell = 0.04 * 640 / rig.width  # about a pixel of the nearest ground at the default rig
    for ob in obstacles:
        raster, x0, z0, c = _ground_shadow(ob, sun, cell)
        nz, nx = raster.shape
        fx, fz = (x - x0) / c, (z - z0) / c
        inside = np.flatnonzero((fx > -1) & (fx < nx) & (fz > -1) & (fz < nz))
        if inside.size == 0:
            continue
        shade = tex.bilinear_points(raster, fx[inside], fz[inside])
        lit[inside] = np.minimum(lit[inside], 1.0 - shade)
    return lit


def _finish(radiance: np.ndarray, shape: tuple[int, int], noise_sigma: float, rng: np.random.Generator) -> np.ndarray:
    """(3, H * W) radiance planes -> (H, W, 3) uint8 BGR plus Gaussian sensor noise.

    The noise is one plane shared by the three channels (luminance noise, as in
    :func:`uadlib.data.synth.common.finish`): camera-like at these levels and a third of the cost.
    """
    h, w = shape
    noise = None
    if noise_sigma > 0:
        noise = rng.standard_normal(h * w, dtype=np.float32) * np.float32(noise_sigma) + np.float32(0.5)
    planes = []
    for c in range(3):
        plane = radiance[c] + (noise if noise is not None else np.float32(0.5))
        planes.append(np.clip(plane, 0, 255, out=plane).astype(np.uint8).reshape(h, w))
    return cv2.merge(planes)


def render_view(
    obstacles: Sequence[Obstacle],
    rig: StereoRig,
    pose: Pose = _ORIGIN,
    camera: str = "left",
    environment: Environment = _DAYLIGHT,
    noise_sigma: float = 0.0,
    seed: int = 0,
) -> CameraView:
    """Render one camera of the rig (``"left"`` or ``"right"``) at ``pose`` (the left camera's pose).

    ``noise_sigma`` adds Gaussian sensor noise (grey levels, one plane shared by the channels) drawn from ``seed``.
    """
    if camera not in ("left", "right"):
        raise ValueError(f"render_view: camera must be 'left' or 'right', got {camera!r}")
    view = _Camera.of(rig, pose, camera)
    return _render_camera(obstacles, _place(obstacles), view, environment, noise_sigma, _noise_rng(seed, camera))


def _noise_rng(seed: int, camera: str) -> np.random.Generator:
    """The sensor-noise stream of one camera: the two cameras of a frame draw independent noise."""
    return np.random.default_rng([seed, 0 if camera == "left" else 1])


def _render_camera(
    obstacles: Sequence[Obstacle],
    placed: list[_Placed],
    view: _Camera,
    environment: Environment,
    noise_sigma: float,
    rng: np.random.Generator,
) -> CameraView:
    """Trace, shade and finish one camera's image of obstacles already ``placed``."""
    traced = _trace(placed, len(obstacles), view)
    radiance = _shade_view(obstacles, placed, view, environment, traced)
    image = _finish(radiance, (view.rig.height, view.rig.width), noise_sigma, rng)
    return CameraView(image, traced.depth, _instances(placed, traced.part_id), traced.full)


def instance_boxes(
    instance: np.ndarray, depth: np.ndarray, n: int, min_pixels: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Tight boxes of the ids 1..n of an instance map.

    Returns ``(boxes (M, 4) xyxy edge coordinates, indices (M,), pixel counts (M,), min depth (M,))``
    for the ids with at least ``min_pixels`` pixels, in increasing index order.
    """
    all_boxes, counts = tight_boxes(instance, n)
    keep = np.flatnonzero(counts >= max(1, min_pixels))
    if keep.size == 0:
        return np.zeros((0, 4)), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    ids = instance.ravel()
    pix = np.flatnonzero(ids > 0)
    near = np.full(n, np.inf)
    np.minimum.at(near, ids[pix] - 1, depth.ravel()[pix])
    return all_boxes[keep].astype(np.float64), keep.astype(np.int64), counts[keep].astype(np.int64), near[keep]


def render_stereo(
    obstacles: Sequence[Obstacle],
    rig: StereoRig,
    pose: Pose = _ORIGIN,
    seed: int = 0,
    min_box_pixels: int = 12,
    environment: Environment = _DAYLIGHT,
    noise_sigma: float = 1.0,
) -> StereoFrame:
    """Render the rectified stereo pair of ``obstacles`` seen from ``pose`` with exact ground truth.

    ``seed`` draws the sensor noise (``noise_sigma`` grey levels, independent in the two cameras);
    the world itself (textures, light) does not depend on it, so a flight that changes the seed per
    frame sees a steady world. Boxes cover every obstacle with at least ``min_box_pixels`` visible
    pixels (walls included; a detector's dataset leaves walls out).
    """
    if min_box_pixels < 1:
        raise ValueError(f"render_stereo: min_box_pixels must be at least 1, got {min_box_pixels}")
    placed = _place(obstacles)  # once for both cameras
    left, right = (
        _render_camera(obstacles, placed, _Camera.of(rig, pose, cam), environment, noise_sigma, _noise_rng(seed, cam))
        for cam in ("left", "right")
    )
    return _frame(obstacles, left.image, right.image, left.depth, left.instance, min_box_pixels)


def render_geometry(
    obstacles: Sequence[Obstacle], rig: StereoRig, pose: Pose = _ORIGIN, min_box_pixels: int = 12
) -> StereoFrame:
    """The ground truth of :func:`render_stereo` without the images: the same depth, instance map,
    boxes and ranges from the same ray caster, several times cheaper; ``left`` and ``right`` are
    empty ``(0, 0, 3)`` arrays. For closed-loop runs that need no pixels."""
    if min_box_pixels < 1:
        raise ValueError(f"render_geometry: min_box_pixels must be at least 1, got {min_box_pixels}")
    placed = _place(obstacles)
    traced = _trace(placed, len(obstacles), _Camera.of(rig, pose))
    empty = np.zeros((0, 0, 3), np.uint8)
    return _frame(obstacles, empty, empty, traced.depth, _instances(placed, traced.part_id), min_box_pixels)


def _instances(placed: list[_Placed], part_id: np.ndarray) -> np.ndarray:
    """Part ids -> 1 + obstacle index (0 for ground and sky), int32."""
    owner = np.array([pl.obstacle for pl in placed] + [-1, -1], np.int32)  # part ids SKY, GROUND index the tail
    return (owner[part_id] + 1).astype(np.int32)


def _frame(
    obstacles: Sequence[Obstacle],
    left: np.ndarray,
    right: np.ndarray,
    depth: np.ndarray,
    instance: np.ndarray,
    min_box_pixels: int,
) -> StereoFrame:
    boxes, indices, _, ranges = instance_boxes(instance, depth, len(obstacles), min_box_pixels)
    kinds = tuple(obstacles[i].kind for i in indices)
    return StereoFrame(left, right, depth, instance, boxes, kinds, indices, ranges)
