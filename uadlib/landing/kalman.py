"""Linear Kalman filter with constant-velocity and constant-acceleration models (paper 004, Section 3).

The paper feeds the sliding-mode controller with Kalman-filtered states; it does not print the
filter, so this is the standard discrete filter. Missing measurements (a detection dropout) are
handled by predicting only; measurement vectors may contain NaN entries, whose rows are skipped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def _matrix(name: str, value: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    arr = np.asarray(value, float)
    if arr.shape != shape:
        raise ValueError(f"Kalman filter: {name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Kalman filter: {name} contains non-finite values")
    return arr


class LinearKalmanFilter:
    """x_k = F x_{k-1} + G u_k + w,  z_k = H x_k + v,  w ~ N(0, Q), v ~ N(0, R).

    Args:
        F: (n, n) state transition.
        H: (m, n) measurement matrix.
        Q: (n, n) process noise covariance.
        R: (m, m) measurement noise covariance.
        x0: (n,) initial state; P0: (n, n) initial covariance.
        G: optional (n, p) control-input matrix for a known input (e.g. commanded acceleration).
    """

    def __init__(self, F, H, Q, R, x0, P0, G=None) -> None:
        F = np.asarray(F, float)
        if F.ndim != 2 or F.shape[0] != F.shape[1]:
            raise ValueError(f"Kalman filter: F must be square, got {F.shape}")
        n = F.shape[0]
        H = np.asarray(H, float)
        if H.ndim != 2 or H.shape[1] != n:
            raise ValueError(f"Kalman filter: H must have shape (m, {n}), got {H.shape}")
        m = H.shape[0]
        self.F, self.H = _matrix("F", F, (n, n)), _matrix("H", H, (m, n))
        self.Q, self.R = _matrix("Q", Q, (n, n)), _matrix("R", R, (m, m))
        self.G = None if G is None else np.asarray(G, float).reshape(n, -1)
        self.x = _matrix("x0", np.reshape(x0, (n, 1)), (n, 1))[:, 0].copy()
        self.P = _matrix("P0", P0, (n, n)).copy()

    def predict(self, u: np.ndarray | None = None) -> np.ndarray:
        """Time update; ``u`` is the known input when G was given. Returns the predicted state."""
        self.x = self.F @ self.x
        if u is not None:
            if self.G is None:
                raise ValueError("Kalman filter: an input u was given but the filter has no G matrix")
            self.x = self.x + self.G @ np.asarray(u, float).reshape(-1)
        self.P = self.F @ self.P @ self.F.T + self.Q
        return self.x

    def update(self, z: np.ndarray | None) -> np.ndarray:
        """Measurement update (Joseph form). ``None`` or all-NaN: no update; NaN rows are skipped."""
        if z is None:
            return self.x
        z = np.asarray(z, float).reshape(-1)
        if z.shape[0] != self.H.shape[0]:
            raise ValueError(f"Kalman filter: measurement must have {self.H.shape[0]} entries, got {z.shape[0]}")
        keep = np.isfinite(z)
        if not keep.any():
            return self.x
        H, R = self.H[keep], self.R[np.ix_(keep, keep)]
        innovation = z[keep] - H @ self.x
        S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T  # P H^T S^-1 (S and P symmetric)
        self.x = self.x + K @ innovation
        I_KH = np.eye(self.x.size) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T
        return self.x

    def step(self, z: np.ndarray | None = None, u: np.ndarray | None = None) -> np.ndarray:
        """Predict, then update with ``z`` when there is a measurement."""
        self.predict(u)
        return self.update(z)


class KinematicKalmanFilter(LinearKalmanFilter):
    """Per-axis kinematic filter; the state is ``[pos(n_axes), vel(n_axes)(, acc(n_axes))]``.

    Only positions are measured. Process noise is piecewise constant with standard deviation
    ``process_noise`` (scalar or per axis): ``model="cv"`` is white acceleration (constant velocity),
    ``model="ca"`` white jerk (constant acceleration). With ``input_acceleration`` the known
    commanded acceleration is an input (constant-velocity model only).
    """

    def __init__(
        self,
        dt: float,
        n_axes: int,
        model: str,
        process_noise: float | Sequence[float] | np.ndarray,
        measurement_noise: float | Sequence[float] | np.ndarray,
        x0: np.ndarray | None = None,
        initial_std: float | np.ndarray = 10.0,
        input_acceleration: bool = False,
    ) -> None:
        orders = {"cv": 2, "ca": 3}
        if dt <= 0 or n_axes < 1 or model not in orders:
            raise ValueError(
                f"KinematicKalmanFilter: need dt > 0, n_axes >= 1, model in {list(orders)}; got "
                f"{dt}, {n_axes}, {model!r}"
            )
        order = orders[model]
        if input_acceleration and order != 2:
            raise ValueError("KinematicKalmanFilter: input_acceleration needs the constant-velocity model")
        self.n_axes, self.model = n_axes, model
        # One-axis blocks, then Kronecker products place them per axis.
        if order == 2:
            F1, g1 = np.array([[1.0, dt], [0.0, 1.0]]), np.array([0.5 * dt**2, dt])
        else:
            F1 = np.array([[1.0, dt, 0.5 * dt**2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
            g1 = np.array([dt**3 / 6, 0.5 * dt**2, dt])
        eye = np.eye(n_axes)
        q = np.broadcast_to(np.asarray(process_noise, float), (n_axes,)) ** 2
        r = np.broadcast_to(np.asarray(measurement_noise, float), (n_axes,)) ** 2
        if np.any(q < 0) or np.any(r <= 0):
            raise ValueError("KinematicKalmanFilter: noise must be non-negative (measurement noise positive)")
        F = np.kron(F1, eye)
        Q = np.kron(np.outer(g1, g1), np.diag(q))
        H = np.kron(np.eye(order)[:1], eye)
        G = np.kron(g1[:, None], eye) if input_acceleration else None
        n = order * n_axes
        x0 = np.zeros(n) if x0 is None else np.asarray(x0, float)
        if x0.shape == (n_axes,):
            x0 = np.concatenate([x0, np.zeros(n - n_axes)])
        P0 = np.diag(np.broadcast_to(np.asarray(initial_std, float), (n,)) ** 2)
        super().__init__(F, H, Q, np.diag(r), x0, P0, G)

    @property
    def position(self) -> np.ndarray:
        return self.x[: self.n_axes]

    @property
    def velocity(self) -> np.ndarray:
        return self.x[self.n_axes : 2 * self.n_axes]

    @property
    def acceleration(self) -> np.ndarray | None:
        """Estimated acceleration (constant-acceleration model), else None."""
        return self.x[2 * self.n_axes :] if self.model == "ca" else None

    def reset_position(self, position: np.ndarray, std: float | np.ndarray) -> None:
        """Re-seat the position (e.g. when the tracked target switches) and widen its covariance."""
        n = self.n_axes
        self.x[:n] = np.asarray(position, float)
        self.P[:n, :] = 0.0
        self.P[:, :n] = 0.0
        self.P[:n, :n] = np.diag(np.broadcast_to(np.asarray(std, float), (n,)) ** 2)
