"""World of the mapping mission (:mod:`uadlib.sim.mission.loop`): box-shaped buildings on flat ground
(:class:`BoxObstacle`, :class:`MappingWorld`) and the sensors that observe it.

* :class:`StereoCameraSim` ray-casts the scene into a z-depth image (invalid = 0) through a pinhole
  model, adds stereo-like noise (sigma = ``k z^2``, the error of depth from disparity) and random
  dropouts, and cuts at the camera's working range (40 m for the ZED 2 of the paper).
* :class:`RadarSim` casts a fan of beams and reports hits with a probability that is high on the
  building's vertical edges (the paper notes that edges are the most reflective) and lower on flat
  faces and the ground, falling with the squared cosine of the incidence angle; it adds range,
  azimuth and elevation noise (elevation is the radar's weak axis) and uniform clutter.

This is a test bench for the detection logic, not a sensor model to tune against.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uadlib.mapping.pose import Pose
from uadlib.stereo.pointcloud import CAMERA_TO_BODY, pixel_rays


@dataclass(frozen=True)
class BoxObstacle:
    """Axis-aligned box in ENU (a building): corners ``lo`` and ``hi`` in metres."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.all((p >= np.subtract(self.lo, margin)) & (p <= np.add(self.hi, margin)), axis=1)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Euclidean distance from each point to the box (0 inside)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        gap = np.maximum(np.maximum(np.subtract(self.lo, p), p - np.asarray(self.hi)), 0.0)
        return np.linalg.norm(gap, axis=1)


def ray_box(origin: np.ndarray, dirs: np.ndarray, box: BoxObstacle) -> np.ndarray:
    """Ray parameter of the first intersection with ``box`` (slab method), inf where missed."""
    d = np.where(np.abs(dirs) < 1e-12, 1e-12, dirs)
    t1 = (np.asarray(box.lo) - origin) / d
    t2 = (np.asarray(box.hi) - origin) / d
    t_near = np.minimum(t1, t2).max(axis=1)
    t_far = np.maximum(t1, t2).min(axis=1)
    hit = t_far >= np.maximum(t_near, 0.0)
    return np.where(hit, np.maximum(t_near, 0.0), np.inf)


@dataclass(frozen=True)
class MappingWorld:
    """Flat ground at z = 0 plus buildings."""

    buildings: tuple[BoxObstacle, ...]

    def raycast(self, origin: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hit of each ray: parameter ``t`` (inf if none) and what was hit (-1 none, 0 ground,
        ``k + 1`` building k)."""
        origin = np.asarray(origin, dtype=np.float64).reshape(3)
        with np.errstate(divide="ignore"):
            t_ground = np.where(dirs[:, 2] < 0, -origin[2] / dirs[:, 2], np.inf)
        t = np.where(t_ground >= 0, t_ground, np.inf)
        kind = np.where(np.isfinite(t), 0, -1)
        for k, b in enumerate(self.buildings):
            tb = ray_box(origin, dirs, b)
            closer = tb < t
            t, kind = np.where(closer, tb, t), np.where(closer, k + 1, kind)
        return t, kind

    def collides(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(p.shape[0], dtype=bool)
        for b in self.buildings:
            out |= b.contains(p, margin)
        return out


@dataclass
class StereoCameraSim:
    """Forward stereo camera rendered as a noisy z-depth image (pinhole intrinsics in pixels)."""

    width: int = 96
    height: int = 72
    fx: float = 60.0
    fy: float = 60.0
    max_depth_m: float = 40.0
    noise_k: float = 0.002
    dropout: float = 0.02
    rotation_bc: np.ndarray = field(default_factory=lambda: CAMERA_TO_BODY.copy())
    translation_bc: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.2, -0.1]))

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    def render(self, world: MappingWorld, pose: Pose, rng: np.random.Generator) -> np.ndarray:
        rays_c = pixel_rays((self.height, self.width), self.fx, self.fy, self.cx, self.cy).reshape(-1, 3)
        r_wc = pose.rotation() @ self.rotation_bc
        origin = pose.rotation() @ self.translation_bc + pose.position
        # With rays of unit z in the camera frame the ray parameter is the z-depth itself.
        t, _ = world.raycast(origin, rays_c @ r_wc.T)
        depth = t + rng.normal(size=t.shape) * self.noise_k * np.where(np.isfinite(t), t, 0.0) ** 2
        bad = ~np.isfinite(t) | (t > self.max_depth_m) | (rng.random(t.shape) < self.dropout) | (depth <= 0)
        depth[bad] = 0.0
        return depth.reshape(self.height, self.width)


@dataclass
class RadarSim:
    """Beam-fan radar aligned with the body frame; returns measured range, azimuth, elevation."""

    az_deg: np.ndarray = field(default_factory=lambda: np.arange(-50.0, 50.01, 1.5))
    el_deg: np.ndarray = field(default_factory=lambda: np.arange(-16.0, 26.01, 2.0))
    max_range_m: float = 120.0
    p_edge: float = 0.6
    p_face: float = 0.05
    p_ground: float = 0.05
    edge_width_m: float = 0.8
    sigma_range_m: float = 0.15
    sigma_az_deg: float = 1.0
    sigma_el_deg: float = 2.0
    clutter_rate: float = 0.05
    clutter_min_range_m: float = 1.0

    def measure(
        self, world: MappingWorld, pose: Pose, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        az, el = np.meshgrid(np.radians(self.az_deg), np.radians(self.el_deg), indexing="ij")
        az, el = az.ravel(), el.ravel()
        dirs_b = np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=1)
        t, kind = world.raycast(pose.position, dirs_b @ pose.rotation().T)
        dirs_w = dirs_b @ pose.rotation().T
        valid = np.isfinite(t) & (t <= self.max_range_m)
        # Flat surfaces return little at grazing incidence: scale by cos^2 of the incidence angle.
        p_det = self.p_ground * dirs_w[:, 2] ** 2
        hit_pts = pose.position + dirs_w * np.where(valid, t, 0.0)[:, None]
        for k, b in enumerate(world.buildings):
            near = np.minimum(np.abs(hit_pts - np.asarray(b.lo)), np.abs(hit_pts - np.asarray(b.hi)))
            cos_inc = np.take_along_axis(np.abs(dirs_w), np.argmin(near, axis=1)[:, None], axis=1)[:, 0]
            on_edge = np.all(near[:, :2] < self.edge_width_m, axis=1)  # vertical edge: a corner reflector
            p_b = np.where(on_edge, self.p_edge, self.p_face * cos_inc**2)
            p_det = np.where(kind == k + 1, p_b, p_det)
        det = valid & (rng.random(t.shape) < p_det)
        n = int(det.sum())
        rng_m = t[det] + rng.normal(0.0, self.sigma_range_m, n)
        az_m = np.degrees(az[det]) + rng.normal(0.0, self.sigma_az_deg, n)
        el_m = np.degrees(el[det]) + rng.normal(0.0, self.sigma_el_deg, n)
        n_clutter = rng.poisson(self.clutter_rate)
        return (
            np.concatenate([rng_m, rng.uniform(self.clutter_min_range_m, self.max_range_m, n_clutter)]),
            np.concatenate([az_m, rng.uniform(-60.0, 60.0, n_clutter)]),
            np.concatenate([el_m, rng.uniform(-30.0, 30.0, n_clutter)]),
        )
