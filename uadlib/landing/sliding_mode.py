"""Reference-model sliding-mode position controller (RMSMC, paper 004 Section 3.2)."""

from __future__ import annotations

import numpy as np

from uadlib.landing.reference_model import ReferenceModel, double_integrator, per_axis_array


def smooth_sign(sigma: np.ndarray, delta: np.ndarray | float) -> np.ndarray:
    """f(sigma) = sigma / (|sigma| + delta), Eq. 30: a sign function without the chattering jump."""
    sigma = np.asarray(sigma, float)
    return sigma / (np.abs(sigma) + delta)


class SlidingModeController:
    """u = u_eq + u_sw on the per-axis double integrator X = [pos, vel], x'' = u / m (Eqs. 26-33).

    E_x = X - X_r, sigma = S E_x (Eq. 27),
    u_eq = -(S B)^-1 S K_c X - (S B)^-1 S A_r E_x + K_0 r with K_c = A - A_r, K_0 = (S B)^-1 S B_r
    (Eq. 29), u_sw = -K_sw f(sigma) with K_sw = eta (S B)^-1 (Eqs. 30-31). Then
    sigma' = -eta f(sigma), so V = sigma^2 / 2 has V' = -eta sigma^2 / (|sigma| + delta) <= 0
    (Eq. 33). The paper calls the switching gain m; it is ``switching_gain`` (eta) here to keep m
    for the mass. The sign of u_sw is the one that makes V' negative (the extraction lost it).

    Args:
        reference: the reference model providing A_r and B_r (its axes are this controller's axes).
        surface: S = (s_pos, s_vel) per axis, both > 0; on sigma = 0 the error decays as
            exp(-s_pos / s_vel t).
        switching_gain: eta (m/s^2, the rate sigma' = -eta sign(sigma) far from the surface).
        boundary_layer: delta in f(sigma); larger is smoother, smaller is stiffer.
        mass: model mass per axis (u is a force).
    """

    def __init__(
        self,
        reference: ReferenceModel,
        surface=(2.0, 1.0),
        switching_gain=1.0,
        boundary_layer=0.1,
        mass=1.0,
    ) -> None:
        n = reference.n_axes
        self.n_axes = n
        self.reference = reference
        given = np.asarray(surface, float)
        s = np.broadcast_to(given, (n, 2)).copy() if given.shape in ((2,), (n, 2)) else None
        if s is None or np.any(s <= 0) or not np.all(np.isfinite(s)):
            raise ValueError(f"surface must be (s_pos, s_vel) > 0, or one such pair per axis; got {surface}")
        self.S = s
        self.switching_gain = per_axis_array("switching_gain", switching_gain, n)
        self.boundary_layer = per_axis_array("boundary_layer", boundary_layer, n)
        self.mass = per_axis_array("mass", mass, n)
        self.A, self.B = double_integrator(self.mass)
        self.SB = np.einsum("ni,ni->n", self.S, self.B)
        self.K_c = self.A - reference.A_r
        self.K_0 = np.einsum("ni,ni->n", self.S, reference.B_r) / self.SB
        self.K_sw = self.switching_gain / self.SB

    def _check(self, name: str, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, float)
        if x.shape != (self.n_axes, 2):
            raise ValueError(f"SlidingModeController: {name} must have shape ({self.n_axes}, 2), got {x.shape}")
        return x

    def sliding_variable(self, x: np.ndarray, x_r: np.ndarray) -> np.ndarray:
        """sigma = S (X - X_r) per axis -> (n,)."""
        return np.einsum("ni,ni->n", self.S, self._check("x", x) - self._check("x_r", x_r))

    def equivalent_control(self, x: np.ndarray, x_r: np.ndarray, r: np.ndarray) -> np.ndarray:
        """u_eq of Eq. 29 -> (n,): the input that keeps sigma' = 0."""
        x, x_r = self._check("x", x), self._check("x_r", x_r)
        e = x - x_r
        s_kc_x = np.einsum("ni,nij,nj->n", self.S, self.K_c, x)
        s_ar_e = np.einsum("ni,nij,nj->n", self.S, self.reference.A_r, e)
        return -(s_kc_x + s_ar_e) / self.SB + self.K_0 * np.asarray(r, float)

    def switching_control(self, sigma: np.ndarray) -> np.ndarray:
        """u_sw = -K_sw f(sigma) -> (n,)."""
        return -self.K_sw * smooth_sign(sigma, self.boundary_layer)

    def control(self, x: np.ndarray, x_r: np.ndarray, r: np.ndarray) -> np.ndarray:
        """u = u_eq + u_sw (Eq. 31) for states (n, 2), reference states (n, 2) and commands (n,)."""
        return self.equivalent_control(x, x_r, r) + self.switching_control(self.sliding_variable(x, x_r))

    def ultimate_bound(self, disturbance_accel: np.ndarray | float) -> np.ndarray:
        """|sigma| beyond which V' < 0 for an acceleration disturbance bounded by ``disturbance_accel``.

        With x'' = u / m + d, sigma' = -eta f(sigma) + s_vel d, so V' < 0 whenever
        |sigma| > delta D / (eta - D), D = s_vel |d|; needs eta > D.
        """
        D = self.S[:, 1] * np.abs(np.asarray(disturbance_accel, float))
        if np.any(D >= self.switching_gain):
            raise ValueError(f"the switching gain {self.switching_gain.tolist()} must exceed s_vel |d| = {D.tolist()}")
        return self.boundary_layer * D / (self.switching_gain - D)
