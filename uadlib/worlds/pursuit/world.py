"""The drone-pursuit world (paper 001): a target quad-rotor flying smooth 3-D trajectories in front of
sky, clouds, textured ground and a tree line, seen by a follower's pinhole camera.

The background is the avoidance simulator's ray-cast world (:func:`uadlib.worlds.obstacles.render_view`:
ground, sky, trees standing 40-90 m away) with a cloud layer; the target is ray-cast on top with
sub-pixel anti-aliasing (:mod:`uadlib.worlds.pursuit.target`); then the camera adds a per-sequence
exposure and colour response, motion blur from its own rotation and sensor noise. Motion is in
:mod:`uadlib.worlds.pursuit.motion`. See docs/sim-pursuit.md for the conventions.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from uadlib.worlds.obstacles import Obstacle, Pose, StereoRig, random_environment, random_obstacle, render_view
from uadlib.worlds.obstacles import textures as tex
from uadlib.worlds.pursuit.motion import CommandedFollower, ScriptedMotion, random_motion
from uadlib.worlds.pursuit.target import TargetLayer, random_drone, render_target

FOLLOWERS = ("commanded", "scripted")
SHUTTER = 0.5  # exposure time as a fraction of the frame interval (motion-blur length)
CLOUD_HEIGHT_M = 600.0


def focal_from_fov(width: int, fov_deg: float) -> float:
    """Focal length in pixels of a pinhole camera ``width`` pixels wide with horizontal view ``fov_deg``."""
    return 0.5 * width / math.tan(math.radians(fov_deg) / 2)


class TreeLine:
    """``n`` random trees 40-90 m from the origin all around: a tree line on the horizon wherever the camera
    looks. Trees may overlap (a dense line), so placement needs no search. Tree ``i`` is drawn from its own
    generator, so it is built only once some camera sees it, and looks the same whenever that happens."""

    MAX_REACH = 3.5  # the largest crown radius of a random tree (metres)

    def __init__(self, seed: int, n: int = 90) -> None:
        rng = np.random.default_rng([seed, 17])
        angle = rng.uniform(-math.pi, math.pi, n)
        radius = np.sqrt(rng.uniform(40.0**2, 90.0**2, n))  # uniform over the annulus
        self.seed = seed
        self.xz = np.stack([radius * np.sin(angle), radius * np.cos(angle)], 1)
        self._built: dict[int, Obstacle] = {}

    def tree(self, i: int) -> Obstacle:
        if i not in self._built:
            rng = np.random.default_rng([self.seed, 18, i])
            self._built[i] = random_obstacle(rng, "tree", float(self.xz[i, 0]), float(self.xz[i, 1]))
        return self._built[i]

    def in_view(self, pose: Pose, rig: StereoRig) -> list[Obstacle]:
        """The trees whose bearing lies within the field of view (plus their reach and a margin): the ray
        caster then places and bounds only those."""
        xz = self.xz - np.array([pose.x, pose.z])
        ahead = xz @ np.array([math.sin(pose.yaw), math.cos(pose.yaw)])
        side = xz @ np.array([math.cos(pose.yaw), -math.sin(pose.yaw)])
        dist = np.hypot(ahead, side)
        half_fov = math.atan(0.5 * math.hypot(rig.width, rig.height) / rig.focal_px)  # the diagonal, for roll
        off = np.abs(np.arctan2(side, ahead)) - np.arcsin(np.minimum(self.MAX_REACH / np.maximum(dist, 1e-9), 1.0))
        keep = np.flatnonzero((off < half_fov + 0.05) | (dist < self.MAX_REACH + 1.0))
        return [self.tree(int(i)) for i in keep]


class PursuitWorld:
    """One pursuit sequence's world: deterministic by ``seed``.

    ``follower="commanded"`` (the default) flies the camera by the commands given to :meth:`step`;
    ``"scripted"`` moves it along the sequence's own smooth reference motion and ignores commands
    (and then :meth:`seek` can jump to any frame). Both start at the same pose, with the target in view.
    ``pace`` scales the speed of the target's path (and of the scripted follower): 0.5 flies the same
    path at half the speed.
    """

    def __init__(
        self,
        seed: int,
        image_size: tuple[int, int] = (640, 480),
        fov_deg: float = 70.0,
        fps: float = 30.0,
        follower: str = "commanded",
        pace: float = 1.0,
    ) -> None:
        width, height = int(image_size[0]), int(image_size[1])
        if width < 16 or height < 16:
            raise ValueError(f"PursuitWorld: image_size must be at least 16x16, got {image_size}")
        if not 10.0 <= fov_deg <= 150.0:
            raise ValueError(f"PursuitWorld: fov_deg must lie in [10, 150], got {fov_deg}")
        if not fps > 0:
            raise ValueError(f"PursuitWorld: fps must be positive, got {fps}")
        if not 0 < pace <= 4:
            raise ValueError(f"PursuitWorld: pace must lie in (0, 4], got {pace}")
        if follower not in FOLLOWERS:
            raise ValueError(f"PursuitWorld: follower must be one of {FOLLOWERS}, got {follower!r}")
        self.seed, self.fps, self.follower = int(seed), float(fps), follower
        self.rig = StereoRig(width, height, focal_from_fov(width, fov_deg))
        rng = np.random.default_rng([self.seed, 15])
        self.motion: ScriptedMotion = dataclasses.replace(random_motion(rng), pace=float(pace))
        self.drone = random_drone(rng)
        self.environment = dataclasses.replace(random_environment(rng), shadows=False)
        self.trees = TreeLine(int(rng.integers(2**31)))
        self._clouds = (float(rng.uniform(-0.8, 0.6)), rng.uniform(0, 1000, 2))  # cover threshold, offset
        self._look = _camera_look(rng)
        centre, yaw, pitch = self.motion.reference(0.0)
        self._commanded = CommandedFollower(centre.copy(), float(yaw), float(pitch), np.zeros(4))
        self._frame = 0
        self._previous_rotation = self.camera_pose.rotation
        self._layer_cache: tuple[int, TargetLayer | None] | None = None  # (frame, layer) of the main view
        self._image_cache: tuple[int, np.ndarray] | None = None

    # --- time -------------------------------------------------------------------------------------

    @property
    def frame_index(self) -> int:
        return self._frame

    @property
    def time(self) -> float:
        """Seconds since the start: ``frame_index / fps``."""
        return self._frame / self.fps

    def step(self, command: object = None) -> None:
        """Advance one frame (1 / fps s). ``command``: ``vx`` (right), ``vy`` (down), ``vz`` (forward) in m/s
        and ``yaw_rate`` (rad/s, positive turns right), as attributes or keys; None hovers."""
        self._previous_rotation = self.camera_pose.rotation
        if self.follower == "commanded":
            self._commanded.step(command, 1.0 / self.fps)
        self._frame += 1

    def seek(self, frame_index: int) -> None:
        """Jump to a frame of the scripted follower (its motion is closed-form in time)."""
        if self.follower != "scripted":
            raise ValueError("PursuitWorld.seek: only a scripted follower can jump in time")
        if frame_index < 0:
            raise ValueError(f"PursuitWorld.seek: frame_index must be non-negative, got {frame_index}")
        self._frame = int(frame_index)
        self._previous_rotation = self._scripted_pose(self.time - 1.0 / self.fps).rotation

    # --- geometry ---------------------------------------------------------------------------------

    def _scripted_pose(self, t: float) -> Pose:
        centre, yaw, pitch = self.motion.reference(t)
        shake = self.motion.shake(t)
        return Pose(
            x=float(centre[0] + shake[3]),
            z=float(centre[2] + shake[5]),
            altitude=float(centre[1] + shake[4]),
            yaw=float(yaw + shake[0]),
            pitch=float(pitch + shake[1]),
            roll=float(shake[2]),
        )

    @property
    def camera_pose(self) -> Pose:
        """The follower camera's pose now (jitter included)."""
        if self.follower == "scripted":
            return self._scripted_pose(self.time)
        f, shake = self._commanded, self.motion.shake(self.time)
        return Pose(
            x=float(f.position[0] + shake[3]),
            z=float(f.position[2] + shake[5]),
            altitude=float(f.position[1] + shake[4]),
            yaw=float(f.yaw + shake[0]),
            pitch=float(f.pitch + shake[1]),
            roll=float(shake[2]),
        )

    @property
    def target_position(self) -> np.ndarray:
        """(3,) world position of the target's centre now."""
        return self.motion.target_position(self.time)

    @property
    def target_rotation(self) -> np.ndarray:
        """3x3 body-to-world rotation of the target (body x right, y up, z forward)."""
        return self.motion.target_rotation(self.time)

    def target_distance(self) -> float:
        """Euclidean distance in metres from the camera centre to the target's centre."""
        return float(np.linalg.norm(self.target_position - self.camera_pose.centre))

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3) ``(u, v, Z)``: pixel-edge coordinates (pixel ``(i, j)`` spans
        ``[j, j + 1] x [i, i + 1]``, as the boxes) and depth along the optical axis."""
        cam = self.camera_pose.world_to_camera(points)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.rig.fx * cam[:, 0] / cam[:, 2] + self.rig.cx + 0.5
            v = self.rig.fy * cam[:, 1] / cam[:, 2] + self.rig.cy + 0.5
        return np.stack([u, v, cam[:, 2]], 1)

    def _target_layer(self, pose: Pose, rig: StereoRig) -> TargetLayer | None:
        env = self.environment
        return render_target(
            self.drone,
            self.target_rotation,
            self.target_position,
            pose.rotation,
            pose.centre,
            rig.focal_px,
            (rig.width, rig.height),
            env.sun_direction,
            env.sun,
            env.ambient,
        )

    def _layer(self) -> TargetLayer | None:
        if self._layer_cache is None or self._layer_cache[0] != self._frame:
            self._layer_cache = (self._frame, self._target_layer(self.camera_pose, self.rig))
        return self._layer_cache[1]

    def target_box(self) -> np.ndarray | None:
        """(4,) float32 xyxy tight box of the visible target (pixel-edge coordinates, 1/ss px), or None."""
        layer = self._layer()
        return None if layer is None or layer.box is None else layer.box.copy()

    def target_alpha(self) -> np.ndarray:
        """(H, W) float32 coverage of each pixel by the target (before blur and noise)."""
        return _alpha_image(self._layer(), self.rig)

    # --- pixels -----------------------------------------------------------------------------------

    def render(self) -> np.ndarray:
        """(H, W, 3) uint8 BGR image of the current instant (cached until the next step)."""
        if self._image_cache is None or self._image_cache[0] != self._frame:
            self._image_cache = (self._frame, self._render(self.camera_pose, self.rig, self._layer()))
        return self._image_cache[1].copy()

    def render_pointed(self, u: float, v: float, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray | None]:
        """The view of a camera at the follower's position with the same focal length, turned so that its
        optical axis passes through frame point ``(u, v)`` (pixel-edge coordinates), ``size = (w, h)``
        pixels: a crop of the frame around ``(u, v)`` but for the slight keystone of an off-axis window,
        rendered at the frame's own resolution and cost proportional to its area. Returns the image and
        the target's box in it (or None)."""
        pose, rig = self.camera_pose, self.rig
        ray = pose.rotation @ np.array([(u - 0.5 - rig.cx) / rig.fx, (v - 0.5 - rig.cy) / rig.fy, 1.0])
        ray /= np.linalg.norm(ray)
        turned = dataclasses.replace(
            pose, yaw=math.atan2(ray[0], ray[2]), pitch=math.asin(float(np.clip(ray[1], -1.0, 1.0)))
        )
        view_rig = StereoRig(int(size[0]), int(size[1]), rig.focal_px)
        layer = self._target_layer(turned, view_rig)
        return self._render(turned, view_rig, layer), None if layer is None else layer.box

    def _render(self, pose: Pose, rig: StereoRig, layer: TargetLayer | None) -> np.ndarray:
        view = render_view(self.trees.in_view(pose, rig), rig, pose, "left", self.environment)
        radiance = view.image.astype(np.float32)
        _add_clouds(radiance, view.depth, rig, pose, self._clouds)
        if layer is not None:
            r0, c0 = layer.origin
            roi = radiance[r0 : r0 + layer.alpha.shape[0], c0 : c0 + layer.alpha.shape[1]]
            roi *= 1.0 - layer.alpha[..., None]
            roi += layer.colour
        img = cv2.LUT(np.clip(radiance + 0.5, 0, 255).astype(np.uint8), self._look[0])
        img = _motion_blur(img, *self._blur())
        return _noise(img, np.random.default_rng([self.seed, 16, self._frame]), self._look[1])

    def _blur(self) -> tuple[float, float]:
        """Image motion ``(du, dv)`` in pixels over the exposure from the camera's rotation: the shift of the
        principal point between the last frame and this one, times the shutter fraction."""
        axis = self.camera_pose.rotation.T @ self._previous_rotation[:, 2]  # last optical axis, camera frame now
        if axis[2] <= 1e-6:
            return 0.0, 0.0
        return SHUTTER * self.rig.fx * axis[0] / axis[2], SHUTTER * self.rig.fy * axis[1] / axis[2]


def _alpha_image(layer: TargetLayer | None, rig: StereoRig) -> np.ndarray:
    alpha = np.zeros((rig.height, rig.width), np.float32)
    if layer is not None:
        r0, c0 = layer.origin
        alpha[r0 : r0 + layer.alpha.shape[0], c0 : c0 + layer.alpha.shape[1]] = layer.alpha
    return alpha


def _motion_blur(img: np.ndarray, du: float, dv: float) -> np.ndarray:
    """Average the image along the segment ``(du, dv)`` px (a linear blur kernel); shorter than 1.5 px: unchanged."""
    length = math.hypot(du, dv)
    if length < 1.5:
        return img
    half = int(math.ceil(length / 2))
    kernel = np.zeros((2 * half + 1, 2 * half + 1), np.float32)
    shift = 4  # fixed-point bits: sub-pixel end points
    a = (int(round((half - du / 2) * 16)), int(round((half - dv / 2) * 16)))
    b = (int(round((half + du / 2) * 16)), int(round((half + dv / 2) * 16)))
    cv2.line(kernel, a, b, 1.0, 1, cv2.LINE_AA, shift)
    return cv2.filter2D(img, -1, kernel / kernel.sum(), borderType=cv2.BORDER_REFLECT)


def _noise(img: np.ndarray, rng: np.random.Generator, sigma: float) -> np.ndarray:
    """Gaussian luminance noise (one plane shared by the channels) of ``sigma`` grey levels, rounded to uint8."""
    noise = rng.standard_normal(img.shape[:2], dtype=np.float32) * np.float32(sigma) + np.float32(0.5)
    return np.clip(img.astype(np.float32) + noise[..., None], 0, 255).astype(np.uint8)


def _camera_look(rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """A sequence's colour response: (256, 1, 3) uint8 LUT (exposure, gamma, colour cast) and a noise level."""
    gain, gamma = rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.25)
    ramp = np.arange(256, dtype=np.float32) / 255
    lut = np.stack([np.clip(255 * ramp**gamma * gain * rng.uniform(0.92, 1.08), 0, 255) for _ in range(3)], -1)
    return lut.astype(np.uint8)[:, None, :], float(rng.uniform(0.8, 3.0))


def _cloud_cover(rig: StereoRig, pose: Pose, clouds: tuple[float, np.ndarray]) -> np.ndarray:
    """(H, W) float32 cloud cover in [0, 1] of a world-fixed layer (a plane ``CLOUD_HEIGHT_M`` up).

    The pattern is the obstacle world's band-limited noise tile at the pixel's footprint on the
    plane (no aliasing towards the horizon), faded out near the horizon. Clouds are soft, so the
    layer is computed on a grid up to four times coarser and resized.
    """
    factor = max(1.0, min(4.0, rig.width / 8, rig.height / 8))  # coarser, but at least 8 x 8 samples
    small = rig.scaled(int(round(rig.width / factor)), int(round(rig.height / factor)))
    rays = small.rays().reshape(-1, 3) @ pose.rotation.T
    norm = np.linalg.norm(rays, axis=1)
    up = rays[:, 1] / norm
    cover = np.zeros(len(rays), np.float32)
    keep = np.flatnonzero(up > 0.02)
    if keep.size:
        r, n, u = rays[keep], norm[keep], up[keep]
        reach = (CLOUD_HEIGHT_M - pose.altitude) / r[:, 1]
        scale = 1.0 / 300.0  # world metres -> tile metres: the 2 m tile spans 600 m of sky
        s = (pose.x + reach * r[:, 0]) * scale + clouds[1][0]
        t = (pose.z + reach * r[:, 2]) * scale + clouds[1][1]
        footprint = reach * n / small.focal_px * scale / np.maximum(u, tex.MIN_COSINE)
        noise = tex.sample_noise(s, t, footprint)
        cover[keep] = np.clip((noise - clouds[0]) / 0.8, 0.0, 1.0) * np.clip((u - 0.02) / 0.12, 0.0, 1.0)
    grid = cover.reshape(small.height, small.width)
    return cv2.resize(grid, (rig.width, rig.height), interpolation=cv2.INTER_LINEAR)


def _add_clouds(
    img: np.ndarray, depth: np.ndarray, rig: StereoRig, pose: Pose, clouds: tuple[float, np.ndarray]
) -> None:
    """Blend the cloud layer into the sky pixels of ``img`` (float32, in place)."""
    sky = np.isinf(depth)
    if not sky.any():
        return
    cover = _cloud_cover(rig, pose, clouds)
    cover *= sky
    img += (np.float32(238.0) - img) * cover[..., None]
