"""Ray-primitive geometry of the obstacle world: the convex parts obstacles are built of (cylinders,
spheres, boxes, cones), ray intersection, signed distance and surface coordinates, in an obstacle's
local frame (x right, y up, z forward of the obstacle, origin at its ground centre)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uadlib.worlds.obstacles import textures as tex

_EPS = 1e-6  # smallest ray parameter counted as a hit (metres of depth)


CYLINDER, SPHERE, BOX, CONE = range(4)


@dataclass(frozen=True)
class Part:
    """One convex primitive of an obstacle with its surface look.

    ``params`` by shape: CYLINDER ``(axis, c1, c2, r, a0, a1)`` (axis index, centre on the two other
    axes in increasing order, radius, extent along the axis); SPHERE ``(cx, cy, cz, r)``; BOX
    ``(x0, y0, z0, x1, y1, z1)``; CONE ``(cx, cz, r, y0, y1)`` (base radius r at y0, apex at y1).
    ``scale`` maps surface metres to texture metres (chosen so wrapped surfaces close seamlessly);
    ``grooves`` are dark lines at these positions along local axis ``groove_axis``, drawn on the
    vertical box faces that run along that axis.
    """

    shape: int
    params: tuple[float, ...]
    material: str
    colour: tuple[float, float, float]
    colour2: tuple[float, float, float]
    offset: tuple[float, float]
    scale: float = 1.0
    grooves: tuple[float, ...] = ()
    groove_axis: int = 2

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Local axis-aligned bounding box ``(lo, hi)``."""
        p = self.params
        if self.shape == CYLINDER:
            axis, c1, c2, r, a0, a1 = int(p[0]), p[1], p[2], p[3], p[4], p[5]
            others = [i for i in range(3) if i != axis]
            lo, hi = np.zeros(3), np.zeros(3)
            lo[axis], hi[axis] = a0, a1
            lo[others[0]], hi[others[0]] = c1 - r, c1 + r
            lo[others[1]], hi[others[1]] = c2 - r, c2 + r
            return lo, hi
        if self.shape == SPHERE:
            c, r = np.array(p[:3]), p[3]
            return c - r, c + r
        if self.shape == BOX:
            return np.array(p[:3]), np.array(p[3:])
        cx, cz, r, y0, y1 = p
        return np.array([cx - r, y0, cz - r]), np.array([cx + r, y1, cz + r])


def wrap_scale(circumference: float) -> float:
    """Texture scale that fits a whole number of macro periods around a closed surface (no seam)."""
    period = tex.MACRO_SCALE * tex.TILE_PERIOD_M
    k = max(1, round(circumference / period))
    return k * period / circumference


def _quadratic_roots(a: np.ndarray, half_b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roots of ``a t² + 2 half_b t + c`` (numerically stable form) and whether they are real."""
    disc = half_b * half_b - a * c
    real = disc >= 0
    sq = np.sqrt(np.where(real, disc, 0.0))
    q = -(half_b + np.where(half_b >= 0, sq, -sq))
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = q / a
        t2 = c / q
    return np.where(real, t1, np.inf), np.where(real, t2, np.inf), real


def _first(t: np.ndarray, ok: np.ndarray | bool) -> np.ndarray:
    return np.where(ok & (t > _EPS), t, np.inf)


def intersect(part: Part, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First hit of rays ``o + t d`` (local frame; ``o`` (3,) or (..., 3), ``d`` (..., 3)) with a part.

    Returns ``(t, face)``: the ray parameter (inf where missed) and a face code (cylinder: 0 side,
    1 low cap, 2 high cap; box: 2 * axis + (0 low, 1 high side); cone: 0 side, 1 base).
    """
    # misses carry inf and parallel rays inf * 0 = nan through the arithmetic; every test on them is False
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return _intersect(part, np.asarray(o, np.float64), d)


def _intersect(part: Part, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = part.params
    if part.shape == SPHERE:
        oc = o - np.array(p[:3])
        a = np.einsum("...i,...i->...", d, d)
        half_b = np.einsum("...i,...i->...", oc, d)
        c = np.einsum("...i,...i->...", oc, oc) - p[3] * p[3]
        t1, t2, _ = _quadratic_roots(a, half_b, c)
        t = np.minimum(_first(t1, True), _first(t2, True))
        # from outside both roots are positive; the smaller is the entry (a ray starting inside sees the exit)
        return t, np.zeros(t.shape, np.int8)
    if part.shape == BOX:
        # slabs, one axis at a time on 1-D component arrays (several times faster than (..., 3) arrays)
        def slab(axis: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            da = d[..., axis]
            inv = 1.0 / np.where(np.abs(da) < 1e-12, 1e-12, da)
            t_lo = (p[axis] - o[..., axis]) * inv
            t_hi = (p[axis + 3] - o[..., axis]) * inv
            return np.minimum(t_lo, t_hi), np.maximum(t_lo, t_hi), (2 * axis + (da < 0)).astype(np.int8)

        near, far, face = slab(0)
        for axis in (1, 2):
            t_in, t_out, code = slab(axis)
            later = t_in > near
            near = np.where(later, t_in, near)
            face = np.where(later, code, face)
            far = np.minimum(far, t_out)
        return np.where((near <= far) & (near > _EPS), near, np.inf), face
    if part.shape == CYLINDER:
        axis, c1, c2, r, a0, a1 = int(p[0]), p[1], p[2], p[3], p[4], p[5]
        i, j = (k for k in range(3) if k != axis)
        oi, oj, oa = o[..., i] - c1, o[..., j] - c2, o[..., axis]
        di, dj, da = d[..., i], d[..., j], d[..., axis]
        a = di * di + dj * dj
        half_b = oi * di + oj * dj
        c = oi * oi + oj * oj - r * r
        t1, t2, _ = _quadratic_roots(np.where(a < 1e-18, 1e-18, a), half_b, c)
        t_side = np.minimum(t1, t2)  # the entry; a ray inside the cylinder never reaches here as a hit
        y_side = oa + t_side * da
        t_side = _first(t_side, (c > 0) & (y_side >= a0) & (y_side <= a1))
        safe = np.where(np.abs(da) < 1e-12, 1e-12, da)
        caps = []
        for level in (a0, a1):
            tc = (level - oa) / safe
            ri, rj = oi + tc * di, oj + tc * dj
            caps.append(_first(tc, ri * ri + rj * rj <= r * r))
        t = np.minimum(t_side, np.minimum(caps[0], caps[1]))
        face = np.where(t == t_side, 0, np.where(t == caps[0], 1, 2)).astype(np.int8)
        return t, face
    cx, cz, r, y0, y1 = p
    h = y1 - y0
    k2 = (r / h) ** 2
    ox, oz, w0 = o[..., 0] - cx, o[..., 2] - cz, y1 - o[..., 1]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    a = dx * dx + dz * dz - k2 * dy * dy
    half_b = ox * dx + oz * dz + k2 * w0 * dy
    c = ox * ox + oz * oz - k2 * w0 * w0
    t1, t2, _ = _quadratic_roots(np.where(np.abs(a) < 1e-18, 1e-18, a), half_b, c)
    sides = []
    for ts in (t1, t2):
        w = w0 - ts * dy
        sides.append(_first(ts, (w >= 0) & (w <= h)))
    t_side = np.minimum(sides[0], sides[1])
    tb = (y0 - o[..., 1]) / np.where(np.abs(dy) < 1e-12, 1e-12, dy)
    bx, bz = ox + tb * dx, oz + tb * dz
    t_base = _first(tb, bx * bx + bz * bz <= r * r)
    t = np.minimum(t_side, t_base)
    return t, np.where(t == t_side, 0, 1).astype(np.int8)


def signed_distance(part: Part, q: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance (N,) from local points (N, 3) to a part's surface, negative inside."""
    p = part.params
    if part.shape == SPHERE:
        return np.linalg.norm(q - np.array(p[:3]), axis=1) - p[3]
    if part.shape == BOX:
        lo, hi = np.array(p[:3]), np.array(p[3:])
        e = np.abs(q - (lo + hi) / 2) - (hi - lo) / 2
        return np.linalg.norm(np.maximum(e, 0.0), axis=1) + np.minimum(e.max(1), 0.0)
    if part.shape == CYLINDER:
        axis, c1, c2, r, a0, a1 = int(p[0]), p[1], p[2], p[3], p[4], p[5]
        i, j = (k for k in range(3) if k != axis)
        er = np.hypot(q[:, i] - c1, q[:, j] - c2) - r
        ea = np.abs(q[:, axis] - (a0 + a1) / 2) - (a1 - a0) / 2
        return np.hypot(np.maximum(er, 0.0), np.maximum(ea, 0.0)) + np.minimum(np.maximum(er, ea), 0.0)
    # cone: a solid of revolution, so the distance is the 2-D distance in the (rho, y) half-plane to the
    # triangle (0, y0), (r, y0), (0, y1); its edge on the axis is not a surface
    cx, cz, r, y0, y1 = p
    rho, y = np.hypot(q[:, 0] - cx, q[:, 2] - cz), q[:, 1]
    d_base = np.hypot(rho - np.clip(rho, 0.0, r), y - y0)
    ex, ey = -r, y1 - y0  # slant edge from (r, y0) to (0, y1)
    s = np.clip(((rho - r) * ex + (y - y0) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
    d_slant = np.hypot(rho - (r + s * ex), y - (y0 + s * ey))
    inside = (y >= y0) & (y <= y1) & (rho <= r * (y1 - y) / (y1 - y0))
    dist = np.minimum(d_base, d_slant)
    return np.where(inside, -dist, dist)


def surface_coordinates(part: Part, q: np.ndarray, face: np.ndarray) -> tuple[np.ndarray, ...]:
    """Local normals (N, 3), surface coordinates s, t (N,) in metres (the part's ``scale`` turns them
    into texture metres), the footprint stretch (N,) where the mapping compresses the pattern, and the
    groove coordinate (N,) (NaN where no grooves)."""
    p = part.params
    n = len(q)
    normal = np.zeros((n, 3))
    stretch = np.ones(n)
    groove = np.full(n, np.nan)
    if part.shape == BOX:
        face_axis, high = face // 2, face % 2
        normal[np.arange(n), face_axis] = np.where(high == 1, 1.0, -1.0)
        s = np.where(face_axis == 0, q[:, 2], q[:, 0])
        t = np.where(face_axis == 1, q[:, 2], q[:, 1])
        if part.grooves:
            on = (face_axis != 1) & (face_axis != part.groove_axis)
            groove = np.where(on, q[:, part.groove_axis], np.nan)
        return normal, s, t, stretch, groove
    if part.shape == SPHERE:
        c, r = np.array(p[:3]), p[3]
        rel = q - c
        normal = rel / r
        rho = np.hypot(rel[:, 0], rel[:, 2])
        phi = np.arctan2(rel[:, 0], rel[:, 2])
        stretch = np.minimum(r / np.maximum(rho, 1e-9), 8.0)
        return normal, r * phi, q[:, 1], stretch, groove
    if part.shape == CYLINDER:
        axis, c1, c2, r = int(p[0]), p[1], p[2], p[3]
        i, j = (k for k in range(3) if k != axis)
        ri, rj = q[:, i] - c1, q[:, j] - c2
        side = face == 0
        normal[:, i] = np.where(side, ri / r, 0.0)
        normal[:, j] = np.where(side, rj / r, 0.0)
        normal[:, axis] = np.where(side, 0.0, np.where(face == 1, -1.0, 1.0))
        phi = np.arctan2(ri, rj)
        s = np.where(side, r * phi, ri)
        t = np.where(side, q[:, axis], rj)
        return normal, s, t, stretch, groove
    cx, cz, r, y0, y1 = p
    rx, rz = q[:, 0] - cx, q[:, 2] - cz
    side = face == 0
    k2 = (r / (y1 - y0)) ** 2
    g = np.stack([rx, k2 * (y1 - q[:, 1]), rz], axis=1)
    g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)
    normal = np.where(side[:, None], g, np.array([0.0, -1.0, 0.0]))
    rho = np.hypot(rx, rz)
    phi = np.arctan2(rx, rz)
    stretch = np.where(side, np.minimum(r / np.maximum(rho, 1e-9), 8.0), 1.0)
    s = np.where(side, r * phi, rx)
    t = np.where(side, q[:, 1], rz)
    return normal, s, t, stretch, groove
