"""Motion of the pursuit world (:mod:`uadlib.worlds.pursuit.world`): the scripted reference follower, the
target's world trajectory and attitude, the camera jitter, and the commanded follower.

Every scripted motion is a closed-form function of time (sums of sinusoids), so any instant of a
sequence can be rendered without stepping through the ones before it. The target's trajectory is
laid out around the *reference* follower: in that camera's frame the target's range sweeps
smoothly between 1 and 12 m (one sinusoid of period 5-7 s plus small faster ones, so that a 5 s
sequence sees both near, <= 5 m, and far ranges), and its bearing and elevation wander with periods
of 5-12 s, inside the field of view except in a quarter of the sequences, whose wider swings take
the target out of view now and then; the target flies at a few metres per second. The trajectory
is then fixed in the world: a follower flown by commands sees it from wherever it is.

World frame as in :mod:`uadlib.worlds.obstacles`: X right (east), Y up, Z forward (north), the
ground is ``Y = 0``; yaw turns right (towards +X).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

GRAVITY = 9.81
NEAR_M, FAR_M = 1.0, 12.0  # the range the target sweeps in the reference camera's frame
MIN_ALTITUDE = 0.5  # the target never flies lower (a smooth floor)
FOLLOWER_LAG_S = 0.25  # time constant of the commanded follower's first-order response
MAX_SPEED, MAX_YAW_RATE = 8.0, 2.0  # commands are clipped to these (m/s per axis, rad/s)
MAX_TILT = 0.6  # radians; the target's thrust tilt is limited to this


@dataclass(frozen=True)
class Sinusoids:
    """``sum_k a_k sin(w_k t + p_k)``, vectorised over ``t``; ``derivative`` is its time derivative."""

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        tt = np.asarray(t, np.float64)[..., None]
        return (self.amplitude * np.sin(self.omega * tt + self.phase)).sum(-1)

    def derivative(self, t: np.ndarray | float) -> np.ndarray:
        tt = np.asarray(t, np.float64)[..., None]
        return (self.amplitude * self.omega * np.cos(self.omega * tt + self.phase)).sum(-1)


def random_sinusoids(rng: np.random.Generator, total: float, periods: tuple[float, float], n: int = 3) -> Sinusoids:
    """``n`` sinusoids with periods drawn in ``periods`` (s) and amplitudes summing to ``total``."""
    weights = rng.uniform(0.3, 1.0, n)
    weights[0] = 1.0  # the first term dominates
    return Sinusoids(
        total * weights / weights.sum(),
        2 * math.pi / rng.uniform(periods[0], periods[1], n),
        rng.uniform(0, 2 * math.pi, n),
    )


def camera_rotation(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """(..., 3, 3) camera-to-world matrices, the convention of :class:`uadlib.worlds.obstacles.Pose`
    (columns: right, down, forward; pitch raises the nose, roll lowers the right side)."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    zero = np.zeros_like(cy)
    forward = np.stack([sy * cp, sp, cy * cp], -1)
    right = np.stack([cy, zero, -sy], -1)
    down = np.stack([sy * sp, -cp, cy * sp], -1)
    right, down = cr[..., None] * right + sr[..., None] * down, cr[..., None] * down - sr[..., None] * right
    return np.stack([right, down, forward], -1)


def _soft_floor(y: np.ndarray, floor: float, sharpness: float = 2.0) -> np.ndarray:
    """Smooth ``max(y, floor)`` (softplus): keeps trajectories differentiable above the ground."""
    return floor + np.logaddexp(0.0, sharpness * (y - floor)) / sharpness


@dataclass(frozen=True)
class ScriptedMotion:
    """The reference follower, its camera jitter and the target, all closed-form in time."""

    origin: np.ndarray  # (3,) reference follower's mean position
    yaw0: float
    pitch0: float
    sway: tuple[Sinusoids, Sinusoids, Sinusoids]  # x, altitude, z of the reference follower
    yaw_sway: Sinusoids
    jitter: tuple[Sinusoids, ...]  # yaw, pitch, roll (rad), x, y, z (m) of the camera shake
    range_s: Sinusoids  # normalised to [-1, 1] by range_norm
    range_norm: float
    bearing: Sinusoids
    elevation: Sinusoids
    heading0: float
    heading: Sinusoids
    wobble: tuple[Sinusoids, Sinusoids]
    pace: float = 1.0  # time scale of the reference follower and the target's path (below 1: slower)

    def reference(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference follower at ``t``: camera centres (..., 3), yaws (...), pitches (...)."""
        tt = self.pace * np.asarray(t, np.float64)
        centre = np.stack([self.origin[i] + self.sway[i](tt) for i in range(3)], -1)
        return centre, self.yaw0 + self.yaw_sway(tt), np.full(tt.shape, self.pitch0)

    def shake(self, t: np.ndarray | float) -> np.ndarray:
        """(..., 6) camera jitter at ``t``: d-yaw, d-pitch, roll (rad), dx, dy, dz (m)."""
        return np.stack([j(t) for j in self.jitter], -1)

    def target_position(self, t: np.ndarray | float) -> np.ndarray:
        """(..., 3) target centre in the world at ``t``."""
        centre, yaw, pitch = self.reference(t)
        tt = self.pace * np.asarray(t, np.float64)
        unit = np.clip(self.range_s(tt) / self.range_norm, -1, 1)
        dist = 0.5 * (NEAR_M + FAR_M) + 0.5 * (FAR_M - NEAR_M) * unit
        az, el = self.bearing(tt), self.elevation(tt)
        rel = np.stack([np.cos(el) * np.sin(az), -np.sin(el), np.cos(el) * np.cos(az)], -1) * dist[..., None]
        rot = camera_rotation(yaw, pitch, np.zeros_like(yaw))
        world = centre + np.einsum("...ij,...j->...i", rot, rel)
        world[..., 1] = _soft_floor(world[..., 1], MIN_ALTITUDE)
        return world

    def target_rotation(self, t: float, h: float = 1e-2) -> np.ndarray:
        """3x3 body-to-world rotation at ``t``: thrust along the acceleration plus gravity, a wandering
        heading, a small wobble."""
        p = self.target_position(np.array([t - h, t, t + h]))
        acc = (p[2] - 2 * p[1] + p[0]) / (h * h)
        up = acc + np.array([0.0, GRAVITY, 0.0])
        up /= np.linalg.norm(up)
        tilt = math.acos(float(np.clip(up[1], -1.0, 1.0)))
        if tilt > MAX_TILT:  # limit the tilt, keeping its direction
            horiz = np.array([up[0], 0.0, up[2]]) / max(math.hypot(up[0], up[2]), 1e-12)
            up = math.cos(MAX_TILT) * np.array([0.0, 1.0, 0.0]) + math.sin(MAX_TILT) * horiz
        wob_p, wob_r = float(self.wobble[0](t)), float(self.wobble[1](t))
        base = camera_rotation(np.array(self.heading0 + float(self.heading(t))), np.array(wob_p), np.array(wob_r))
        # body axes from a level drone (x right, y up, z forward) wobbled, then tilted onto the thrust axis
        body = np.stack([base[:, 0], -base[:, 1], base[:, 2]], 1)
        return _align(np.array([0.0, 1.0, 0.0]), up) @ body


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b`` (Rodrigues)."""
    v = np.cross(a, b)
    c = float(a @ b)
    if c < -1 + 1e-9:
        return -np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def random_motion(rng: np.random.Generator) -> ScriptedMotion:
    """Draw the scripted motion of one pursuit sequence."""
    range_s = random_sinusoids(rng, 1.0, (5.0, 7.0), 1)
    extra = random_sinusoids(rng, float(rng.uniform(0.05, 0.15)), (2.5, 4.0), 2)
    range_s = Sinusoids(*(np.concatenate([a, b]) for a, b in zip(_fields(range_s), _fields(extra))))
    # a quarter of the sequences swing wide enough to leave the view now and then (half the view is 0.61 rad)
    wide = rng.random() < 0.25
    bearing = random_sinusoids(rng, float(rng.uniform(0.8, 1.1) if wide else rng.uniform(0.1, 0.38)), (4.0, 12.0))
    return ScriptedMotion(
        origin=np.array([rng.uniform(-5, 5), rng.uniform(4.0, 8.0), rng.uniform(-5, 5)]),
        yaw0=float(rng.uniform(-math.pi, math.pi)),
        pitch0=float(rng.uniform(-0.12, 0.08)),
        sway=(
            random_sinusoids(rng, float(rng.uniform(0.5, 4.0)), (8.0, 25.0)),
            random_sinusoids(rng, float(rng.uniform(0.2, 1.0)), (6.0, 20.0)),
            random_sinusoids(rng, float(rng.uniform(0.5, 4.0)), (8.0, 25.0)),
        ),
        yaw_sway=random_sinusoids(rng, float(rng.uniform(0.05, 0.5)), (6.0, 20.0)),
        jitter=tuple(
            random_sinusoids(rng, a, (0.25, 1.5)) for a in (*rng.uniform(0.001, 0.006, 3), *rng.uniform(0.002, 0.01, 3))
        ),
        range_s=range_s,
        range_norm=float(np.abs(range_s.amplitude).sum()),
        bearing=bearing,
        elevation=random_sinusoids(rng, float(rng.uniform(0.05, 0.22)), (5.0, 12.0)),
        heading0=float(rng.uniform(-math.pi, math.pi)),
        heading=random_sinusoids(rng, float(rng.uniform(0.3, 3.0)), (4.0, 14.0)),
        wobble=(random_sinusoids(rng, 0.04, (0.4, 1.2), 2), random_sinusoids(rng, 0.04, (0.4, 1.2), 2)),
    )


def _fields(s: Sinusoids) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return s.amplitude, s.omega, s.phase


def command_values(command: object) -> np.ndarray:
    """``(vx, vy, vz, yaw_rate)`` of a command given as a mapping or an object with those attributes
    (missing ones are 0; None is hover), clipped to the follower's limits."""
    names = ("vx", "vy", "vz", "yaw_rate")
    if command is None:
        values = [0.0] * 4
    elif isinstance(command, Mapping):
        values = [float(command.get(k, 0.0)) for k in names]
    else:
        values = [float(getattr(command, k, 0.0)) for k in names]
    out = np.array(values, np.float64)
    if not np.isfinite(out).all():
        raise ValueError(f"follower command must be finite, got {dict(zip(names, values))}")
    limit = np.array([MAX_SPEED, MAX_SPEED, MAX_SPEED, MAX_YAW_RATE])
    return np.clip(out, -limit, limit)


@dataclass
class CommandedFollower:
    """A follower flown by velocity commands in its own level frame through a first-order lag.

    ``velocity`` is ``(vx right, vy down, vz forward, yaw_rate)`` as it responds; the camera keeps a
    fixed pitch (a gimbal) and shakes with the scripted jitter on top.
    """

    position: np.ndarray
    yaw: float
    pitch: float
    velocity: np.ndarray

    def step(self, command: object, dt: float, lag: float = FOLLOWER_LAG_S) -> None:
        target = command_values(command)
        self.velocity = self.velocity + (1.0 - math.exp(-dt / lag)) * (target - self.velocity)
        vx, vy, vz, rate = self.velocity
        yaw_mid = self.yaw + 0.5 * rate * dt  # midpoint heading: exact for a constant turn rate to first order
        right = np.array([math.cos(yaw_mid), 0.0, -math.sin(yaw_mid)])
        forward = np.array([math.sin(yaw_mid), 0.0, math.cos(yaw_mid)])
        self.position = self.position + dt * (vx * right + vz * forward - vy * np.array([0.0, 1.0, 0.0]))
        self.position[1] = max(self.position[1], 0.3)
        self.yaw += rate * dt
