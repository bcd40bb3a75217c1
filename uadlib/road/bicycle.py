"""Kinematic bicycle model of a road vehicle, referenced at the rear axle.

State z = (x, y, ψ, v): rear-axle position, heading and speed; input u = (a, δ): longitudinal
acceleration and front-wheel steering angle. With wheelbase L::

    ẋ = v cos ψ,   ẏ = v sin ψ,   ψ̇ = v tan δ / L,   v̇ = a

At constant δ the rear axle drives a circle of radius L / tan δ; the yaw rate is v tan δ / L and the
lateral acceleration v² tan δ / L. These are the quantities paper 002 compares (speed, lateral
acceleration, front-wheel angle, yaw rate). The model ignores tyre slip, which is fair at the
moderate lateral accelerations of lane changes (a few m/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

STATE_DIM = 4
INPUT_DIM = 2


@dataclass(frozen=True)
class BicycleParams:
    """Geometry and actuator limits.

    Attributes:
        wheelbase: L, metres.
        length, width: body size, metres (for collision geometry).
        rear_overhang: rear bumper to rear axle, metres.
        max_steer: |δ| limit, radians.
        max_steer_rate: |δ̇| limit, rad/s.
        accel_bounds: (min, max) acceleration, m/s² (min is the hardest braking).
        max_speed: m/s.
        max_lateral_accel: |v² tan δ / L| a controller may ask for (tyre grip and comfort), m/s²; it
            caps the steering angle at speed, see :meth:`steer_limit`.
    """

    wheelbase: float = 2.7
    length: float = 4.6
    width: float = 1.85
    rear_overhang: float = 0.9
    max_steer: float = 0.5
    max_steer_rate: float = 0.6
    accel_bounds: tuple[float, float] = (-6.0, 2.5)
    max_speed: float = 40.0
    max_lateral_accel: float = 4.0

    def __post_init__(self) -> None:
        if not (self.wheelbase > 0 and self.length > 0 and self.width > 0):
            raise ValueError("BicycleParams: wheelbase, length and width must be positive")
        if not 0 < self.max_steer < np.pi / 2:
            raise ValueError(f"BicycleParams.max_steer must be in (0, pi/2), got {self.max_steer}")
        if not self.accel_bounds[0] < 0 < self.accel_bounds[1]:
            raise ValueError(f"BicycleParams.accel_bounds must straddle 0, got {self.accel_bounds}")

    def steer_limit(self, speed: np.ndarray | float) -> np.ndarray:
        """Largest |δ| at the given speed(s): min(max_steer, atan(a_y,max·L / v²))."""
        v2 = np.maximum(np.asarray(speed, np.float64), 1e-3) ** 2
        return np.minimum(self.max_steer, np.arctan(self.max_lateral_accel * self.wheelbase / v2))

    @property
    def centre_offset(self) -> float:
        """Distance from the rear axle forward to the body centre."""
        return self.length / 2 - self.rear_overhang


def derivative(z: np.ndarray, u: np.ndarray, wheelbase: float) -> np.ndarray:
    """ż for states (..., 4) and inputs (..., 2); broadcasts over leading axes."""
    x, y, psi, v = np.moveaxis(np.asarray(z, np.float64), -1, 0)
    a, delta = np.moveaxis(np.asarray(u, np.float64), -1, 0)
    parts = np.broadcast_arrays(v * np.cos(psi), v * np.sin(psi), v * np.tan(delta) / wheelbase, a)
    return np.stack(parts, axis=-1)


def euler_step(z: np.ndarray, u: np.ndarray, dt: float, wheelbase: float) -> np.ndarray:
    """One forward-Euler step of a single state (scalar arithmetic: the MPC and the planner take
    thousands of these per second, where array overhead would dominate)."""
    x, y, psi, v = float(z[0]), float(z[1]), float(z[2]), float(z[3])
    a, delta = float(u[0]), float(u[1])
    return np.array(
        [
            x + dt * v * math.cos(psi),
            y + dt * v * math.sin(psi),
            psi + dt * v * math.tan(delta) / wheelbase,
            v + dt * a,
        ]
    )


def jacobians(z: np.ndarray, u: np.ndarray, wheelbase: float) -> tuple[np.ndarray, np.ndarray]:
    """∂ż/∂z (..., 4, 4) and ∂ż/∂u (..., 4, 2) at (z, u), for linearising along a trajectory."""
    z = np.asarray(z, np.float64)
    u = np.asarray(u, np.float64)
    psi, v = z[..., 2], z[..., 3]
    delta = u[..., 1]
    lead = np.broadcast_shapes(z.shape[:-1], u.shape[:-1])
    A = np.zeros(lead + (4, 4))
    B = np.zeros(lead + (4, 2))
    A[..., 0, 2] = -v * np.sin(psi)
    A[..., 0, 3] = np.cos(psi)
    A[..., 1, 2] = v * np.cos(psi)
    A[..., 1, 3] = np.sin(psi)
    A[..., 2, 3] = np.tan(delta) / wheelbase
    B[..., 2, 1] = v / (wheelbase * np.cos(delta) ** 2)
    B[..., 3, 0] = 1.0
    return A, B


class KinematicBicycle:
    """The kinematic bicycle (the host-car model of paper 002's avoidance simulation) with input
    saturation and RK4 integration.

    Args:
        params: geometry and limits; ``step`` clips the inputs to them so a controller can never
            command the impossible.
    """

    def __init__(self, params: BicycleParams | None = None) -> None:
        self.params = params or BicycleParams()

    def clip_input(self, u: np.ndarray, previous_steer: float | None = None, dt: float | None = None) -> np.ndarray:
        """Saturate acceleration and steering (and the steering rate when the previous angle is given)."""
        p = self.params
        a = float(np.clip(u[0], *p.accel_bounds))
        delta = float(np.clip(u[1], -p.max_steer, p.max_steer))
        if previous_steer is not None and dt is not None:
            step = p.max_steer_rate * dt
            delta = float(np.clip(delta, previous_steer - step, previous_steer + step))
        return np.array([a, delta])

    def step(self, z: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """Advance one step with the input held constant (RK4); speed is kept in [0, max_speed]."""
        z = np.asarray(z, np.float64)
        u = self.clip_input(np.asarray(u, np.float64))
        L = self.params.wheelbase
        k1 = derivative(z, u, L)
        k2 = derivative(z + dt / 2 * k1, u, L)
        k3 = derivative(z + dt / 2 * k2, u, L)
        k4 = derivative(z + dt * k3, u, L)
        nxt = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        # A braking car stops; it does not reverse.
        nxt[3] = np.clip(nxt[3], 0.0, self.params.max_speed)
        return nxt

    def simulate(self, z0: np.ndarray, inputs: np.ndarray, dt: float) -> np.ndarray:
        """States (N+1, 4) from z0 under the input sequence (N, 2)."""
        out = np.empty((len(inputs) + 1, STATE_DIM))
        out[0] = z0
        for k, u in enumerate(inputs):
            out[k + 1] = self.step(out[k], u, dt)
        return out

    def yaw_rate(self, v: np.ndarray, delta: np.ndarray) -> np.ndarray:
        return np.asarray(v) * np.tan(delta) / self.params.wheelbase

    def lateral_acceleration(self, v: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """v·ψ̇ = v² tan δ / L, the centripetal acceleration of the rear axle."""
        return np.asarray(v) ** 2 * np.tan(delta) / self.params.wheelbase

    def turning_radius(self, delta: float) -> float:
        """Rear-axle turning radius L / tan δ (infinite for δ = 0)."""
        t = np.tan(delta)
        return float("inf") if t == 0 else float(self.params.wheelbase / abs(t))

    def body_centre(self, z: np.ndarray) -> np.ndarray:
        """Body-centre position (..., 2) of states (..., 4)."""
        z = np.asarray(z)
        c = self.params.centre_offset
        return np.stack([z[..., 0] + c * np.cos(z[..., 2]), z[..., 1] + c * np.sin(z[..., 2])], axis=-1)
