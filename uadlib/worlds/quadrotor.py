"""Point-mass quad-rotor with a first-order attitude loop, and a gusty wind field.

The translational part is the Newton-Euler model of paper 004 Section 3.1, r' = v,
m v' = -m g e_z + R e_z F + drag; the inner attitude loop (which the paper closes separately) is
reduced to a first-order lag from the commanded to the actual roll and pitch, so the camera tilts
realistically while the vehicle accelerates (the reason Eq. 14 exists).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters; the mass is the paper's 5.7 kg vehicle (Section 4.5)."""

    mass: float = 5.7
    gravity: float = 9.81
    drag_coefficient: float = 0.5  # N per m/s of air-relative velocity (linear rotor drag)
    attitude_time_constant: float = 0.1  # s, closed-loop roll/pitch response
    max_tilt_deg: float = 25.0
    max_thrust_to_weight: float = 2.0

    def __post_init__(self) -> None:
        for name in ("mass", "gravity", "attitude_time_constant", "max_tilt_deg", "max_thrust_to_weight"):
            if not getattr(self, name) > 0:
                raise ValueError(f"QuadrotorParams.{name} must be positive, got {getattr(self, name)}")
        if self.drag_coefficient < 0:
            raise ValueError(f"QuadrotorParams.drag_coefficient must be >= 0, got {self.drag_coefficient}")


def force_to_attitude(force: np.ndarray, params: QuadrotorParams) -> tuple[float, float, float]:
    """Desired total force (world, N) -> (roll, pitch, thrust) for zero yaw, with tilt and thrust limits.

    Inverts R e_z F = (F cos(roll) sin(pitch), -F sin(roll), F cos(roll) cos(pitch)), i.e. the
    paper's virtual inputs u_x, u_y, u_z. The vertical component has priority: the horizontal part
    is scaled down until the tilt limit holds.
    """
    fx, fy, fz = (float(v) for v in force)
    max_thrust = params.max_thrust_to_weight * params.mass * params.gravity
    fz = min(max(fz, 0.05 * params.mass * params.gravity), max_thrust)
    horizontal = np.hypot(fx, fy)
    limit = fz * np.tan(np.radians(params.max_tilt_deg))
    if horizontal > limit:
        fx, fy = fx * limit / horizontal, fy * limit / horizontal
    thrust = min(float(np.sqrt(fx * fx + fy * fy + fz * fz)), max_thrust)
    roll = float(np.arcsin(np.clip(-fy / thrust, -1.0, 1.0)))
    pitch = float(np.arctan2(fx, fz))
    return roll, pitch, thrust


class PointMassQuadrotor:
    """Integrates the translational dynamics with semi-implicit Euler; yaw is held at zero."""

    def __init__(self, params: QuadrotorParams, position: np.ndarray, velocity: np.ndarray | None = None) -> None:
        self.params = params
        self.position = np.asarray(position, float).reshape(3).copy()
        self.velocity = np.zeros(3) if velocity is None else np.asarray(velocity, float).reshape(3).copy()
        self.roll = 0.0
        self.pitch = 0.0
        self.thrust = params.mass * params.gravity

    def thrust_vector(self) -> np.ndarray:
        """R e_z F in the world frame (N)."""
        cr, sr, cp, sp = np.cos(self.roll), np.sin(self.roll), np.cos(self.pitch), np.sin(self.pitch)
        return self.thrust * np.array([cr * sp, -sr, cr * cp])

    def acceleration(self, wind: np.ndarray) -> np.ndarray:
        p = self.params
        drag = p.drag_coefficient * (np.asarray(wind, float) - self.velocity)
        return (self.thrust_vector() + drag) / p.mass - np.array([0.0, 0.0, p.gravity])

    def step(self, force_command: np.ndarray, dt: float, wind: np.ndarray | None = None) -> np.ndarray:
        """Apply a desired total force (world frame, gravity compensation included) for ``dt`` s."""
        roll_d, pitch_d, thrust = force_to_attitude(force_command, self.params)
        blend = 1.0 - np.exp(-dt / self.params.attitude_time_constant)  # exact first-order lag
        self.roll += blend * (roll_d - self.roll)
        self.pitch += blend * (pitch_d - self.pitch)
        self.thrust = thrust
        acc = self.acceleration(np.zeros(3) if wind is None else wind)
        self.velocity = self.velocity + dt * acc
        self.position = self.position + dt * self.velocity
        return acc


@dataclass(frozen=True)
class Gust:
    """A discrete 1-cosine gust: wind rises from 0 to ``peak`` (m/s, world) and back over ``duration_s``."""

    start_s: float
    duration_s: float
    peak: tuple[float, float, float]


class WindField:
    """Mean wind + first-order Gauss-Markov turbulence (per axis) + discrete 1-cosine gusts."""

    def __init__(
        self,
        mean=(0.0, 0.0, 0.0),
        turbulence_std: float = 0.0,
        correlation_time_s: float = 2.0,
        gusts: tuple[Gust, ...] = (),
        seed: int = 0,
    ) -> None:
        if turbulence_std < 0 or correlation_time_s <= 0:
            raise ValueError("WindField: turbulence_std must be >= 0 and correlation_time_s > 0")
        self.mean = np.asarray(mean, float).reshape(3)
        self.turbulence_std = turbulence_std
        self.correlation_time_s = correlation_time_s
        self.gusts = tuple(gusts)
        self.seed = seed

    def series(self, t: np.ndarray) -> np.ndarray:
        """Wind velocity (N, 3) at the uniformly spaced times ``t``."""
        t = np.asarray(t, float)
        out = np.broadcast_to(self.mean, (t.size, 3)).copy()
        if self.turbulence_std > 0 and t.size > 1:
            dt = t[1] - t[0]
            phi = np.exp(-dt / self.correlation_time_s)
            rng = np.random.default_rng(self.seed)
            drive = rng.normal(0.0, self.turbulence_std * np.sqrt(1 - phi**2), (t.size, 3))
            state = rng.normal(0.0, self.turbulence_std, 3)  # stationary from the first sample
            out[0] += state
            for k in range(1, t.size):  # AR(1) recursion is sequential in time
                state = phi * state + drive[k]
                out[k] += state
        for gust in self.gusts:
            phase = (t - gust.start_s) / gust.duration_s
            inside = (phase >= 0) & (phase <= 1)
            out += np.where(inside, 0.5 * (1 - np.cos(2 * np.pi * phase)), 0.0)[:, None] * np.asarray(gust.peak, float)
        return out
