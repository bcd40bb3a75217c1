"""Second-order reference model that shapes the set-point transition (paper 004, Section 3.1)."""

from __future__ import annotations

import numpy as np


def per_axis_array(name: str, value, n_axes: int, positive: bool = True) -> np.ndarray:
    """Broadcast a scalar or per-axis parameter to (n_axes,), checking it is finite (and positive)."""
    arr = np.asarray(value, float)
    try:
        arr = np.broadcast_to(arr, (n_axes,)).copy()
    except ValueError:
        raise ValueError(f"{name} must be a scalar or have {n_axes} entries (one per axis), got {arr.shape}") from None
    if not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
        raise ValueError(f"{name} must be finite{' and positive' if positive else ''}, got {arr.tolist()}")
    return arr


def double_integrator(mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis position model X = [pos, vel], x'' = u / m: A (n, 2, 2) and B (n, 2)."""
    n = mass.shape[0]
    A = np.zeros((n, 2, 2))
    A[:, 0, 1] = 1.0
    B = np.zeros((n, 2))
    B[:, 1] = 1.0 / mass
    return A, B


class ReferenceModel:
    """X_r' = A_r X_r + B_r r, Y_r = C_r X_r per axis, X_r = [Pos_m, Vel_m] (paper 004, Eqs. 24-25).

    A_r = [[0, 1], [-k_m1, -k_m2]] is Hurwitz for k_m1, k_m2 > 0 (natural frequency sqrt(k_m1),
    damping k_m2 / (2 sqrt(k_m1))). B_r = B (-C_r A_r^-1 B)^-1 gives unit DC gain from r to Pos_m,
    which for the double integrator is B_r = [0, k_m1]^T whatever the mass. All axes step together;
    gains may differ per axis.
    """

    def __init__(self, k_m1, k_m2, n_axes: int = 1, mass=1.0, state: np.ndarray | None = None) -> None:
        if n_axes < 1:
            raise ValueError(f"ReferenceModel: n_axes must be >= 1, got {n_axes}")
        self.n_axes = n_axes
        self.k_m1 = per_axis_array("k_m1", k_m1, n_axes)
        self.k_m2 = per_axis_array("k_m2", k_m2, n_axes)
        self.A_r = np.zeros((n_axes, 2, 2))
        self.A_r[:, 0, 1] = 1.0
        self.A_r[:, 1, 0] = -self.k_m1
        self.A_r[:, 1, 1] = -self.k_m2
        self.C_r = np.array([1.0, 0.0])
        _, B = double_integrator(per_axis_array("mass", mass, n_axes))
        # B_r = B (-C_r A_r^-1 B)^-1, one scalar inverse per axis.
        steady = -np.einsum("j,njk,nk->n", self.C_r, np.linalg.inv(self.A_r), B)
        self.B_r = B / steady[:, None]
        self.state = np.zeros((n_axes, 2))
        if state is not None:
            self.reset(state)

    def reset(self, state: np.ndarray) -> None:
        """Set X_r, e.g. to the vehicle's current state so the reference starts where the vehicle is."""
        state = np.asarray(state, float)
        if state.shape != (self.n_axes, 2):
            raise ValueError(f"ReferenceModel.reset: state must have shape ({self.n_axes}, 2), got {state.shape}")
        self.state = state.copy()

    def derivative(self, state: np.ndarray, r: np.ndarray) -> np.ndarray:
        """X_r' for states (n, 2) and commands (n,)."""
        return np.einsum("nij,nj->ni", self.A_r, state) + self.B_r * np.asarray(r, float)[..., None]

    def dc_gain(self) -> np.ndarray:
        """-C_r A_r^-1 B_r per axis (ones by construction)."""
        return -np.einsum("j,njk,nk->n", self.C_r, np.linalg.inv(self.A_r), self.B_r)

    def step(self, r: np.ndarray, dt: float) -> np.ndarray:
        """Advance by ``dt`` with ``r`` held (classical RK4; equilibria are preserved exactly)."""
        r = np.broadcast_to(np.asarray(r, float), (self.n_axes,))
        x = self.state
        k1 = self.derivative(x, r)
        k2 = self.derivative(x + 0.5 * dt * k1, r)
        k3 = self.derivative(x + 0.5 * dt * k2, r)
        k4 = self.derivative(x + dt * k3, r)
        self.state = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return self.state

    def limit_command(self, r: np.ndarray, max_acceleration) -> np.ndarray:
        """Clip r so that the model's acceleration Vel_m' = k_m1 (r - Pos_m) - k_m2 Vel_m stays within
        +-``max_acceleration`` per axis. The model stays linear in r, so the sliding-mode equivalent
        control remains exact; only the command is shaped to what the vehicle can fly.
        """
        a_max = per_axis_array("max_acceleration", max_acceleration, self.n_axes)
        pos, vel = self.state[:, 0], self.state[:, 1]
        accel = self.k_m1 * (np.asarray(r, float) - pos) - self.k_m2 * vel
        return pos + (np.clip(accel, -a_max, a_max) + self.k_m2 * vel) / self.k_m1

    def ramp_command(
        self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray | None = None
    ) -> np.ndarray:
        """Command r that makes Pos_m follow a moving target without lag.

        Substituting Pos_m = p(t) into Pos_m'' + k_m2 Pos_m' + k_m1 Pos_m = k_m1 r gives
        r = p + (k_m2 p' + p'') / k_m1: with the target's velocity (and acceleration) the reference
        then coincides with the target instead of trailing it by (k_m2 / k_m1) v.
        """
        feed = self.k_m2 * np.asarray(velocity, float)
        if acceleration is not None:
            feed = feed + np.asarray(acceleration, float)
        return np.asarray(position, float) + feed / self.k_m1
