"""Linear time-varying MPC for combined lateral and longitudinal control with obstacle constraints.

Paper 002 tracks the local plan with MPC. Here, at every control step:

1. the kinematic bicycle (``bicycle.py``) is linearised along a nominal trajectory (the previous
   solution shifted by one step, re-simulated from the current state) with the Euler discretisation
   z_{k+1} ≈ A_k z_k + B_k u_k + c_k;
2. the states are eliminated ("condensing"), z_k = c̄_k + S_k U, so the only variables are the N
   inputs U = (a_k, δ_k) and one slack per obstacle plus one for the road edges;
3. the cost penalises the path-frame lateral and longitudinal errors, heading and speed errors against
   the reference, the inputs' deviation from the reference inputs and their step-to-step changes;
4. inputs are hard-bounded (acceleration, steering angle, steering rate, v ≥ 0; the steering bound
   shrinks with speed to cap the lateral acceleration v² tan δ / L); each obstacle is a
   superellipse (p-norm ball, p = 4 by default) around it, semi-axes 2^(1/p)·(sum of both vehicles'
   half extents) + margin, which covers the Minkowski sum of the two rectangles; the constraint
   g(c) = ‖E Rᵀ(c - o)‖_p - 1 ≥ -s on the ego body centre c is linearised at the nominal. g is convex,
   so its linearisation under-estimates it: a satisfied linear constraint implies a satisfied
   superellipse constraint (for the linearised centre);
5. the slacks carry an exact (linear) plus quadratic penalty, so the constraints hold whenever they can
   and the QP stays feasible when they cannot (noisy or late detections);
6. the QP is solved by the interior point method of :mod:`uadlib.road.qp` and the first input applied.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uadlib.road.bicycle import BicycleParams, derivative, euler_step, jacobians
from uadlib.road.qp import solve_qp

NX, NU = 4, 2


@dataclass(frozen=True)
class MPCConfig:
    """Horizon, weights, and constraint settings (SI units; weights are on squared errors)."""

    horizon: int = 25
    dt: float = 0.1
    w_lateral: float = 4.0
    w_longitudinal: float = 0.02
    w_heading: float = 20.0
    w_speed: float = 1.0
    w_accel: float = 0.05
    w_steer: float = 5.0
    w_accel_rate: float = 10.0
    w_steer_rate: float = 400.0
    terminal_factor: float = 3.0
    obstacle_margin: float = 0.5
    obstacle_norm: float = 4.0
    slack_linear: float = 2e3
    slack_quadratic: float = 2e4
    sqp_iterations: int = 1
    standstill_speed: float = 1.0

    def __post_init__(self) -> None:
        if self.horizon < 1 or not self.dt > 0:
            raise ValueError(f"MPCConfig needs horizon >= 1 and dt > 0, got {self.horizon}, {self.dt}")
        if self.sqp_iterations < 1:
            raise ValueError("MPCConfig.sqp_iterations must be >= 1")


@dataclass(frozen=True)
class ObstacleForecast:
    """An obstacle vehicle predicted over the horizon.

    Attributes:
        centres: (N+1, 2) predicted body-centre positions at steps 0..N.
        heading: its heading (rad), constant over the horizon.
        half_length, half_width: half of its body size (m).
    """

    centres: np.ndarray
    heading: float
    half_length: float
    half_width: float


@dataclass(frozen=True)
class MPCSolution:
    inputs: np.ndarray  # (N, 2) planned (a, δ)
    states: np.ndarray  # (N+1, 4) nominal nonlinear prediction under those inputs
    slacks: np.ndarray  # (n_obstacles + 1,), the last one the road edges'
    status: str
    iterations: int


@dataclass
class _Condensed:
    const: np.ndarray  # (N, 4) predicted states at U = 0
    sens: np.ndarray  # (N, 4, 2N) sensitivity of z_{k+1} to U
    nominal: np.ndarray = field(default_factory=lambda: np.zeros(0))


def euler_rollout(z0: np.ndarray, inputs: np.ndarray, dt: float, wheelbase: float) -> np.ndarray:
    """States (N+1, 4) of the Euler-discretised model the MPC predicts with."""
    out = np.empty((len(inputs) + 1, NX))
    out[0] = z0
    for k, u in enumerate(inputs):
        out[k + 1] = euler_step(out[k], u, dt, wheelbase)
    return out


def _condense(nominal: np.ndarray, inputs: np.ndarray, dt: float, wheelbase: float) -> _Condensed:
    """z_{k+1} = const_k + sens_k U for the linearisation along (nominal, inputs)."""
    n = len(inputs)
    Aj, Bj = jacobians(nominal[:-1], inputs, wheelbase)
    A = np.eye(NX) + dt * Aj
    B = dt * Bj
    f = nominal[:-1] + dt * derivative(nominal[:-1], inputs, wheelbase)
    c = f - np.einsum("kij,kj->ki", A, nominal[:-1]) - np.einsum("kij,kj->ki", B, inputs)
    const = np.empty((n, NX))
    sens = np.zeros((n, NX, NU * n))
    prev_c, prev_s = nominal[0], np.zeros((NX, NU * n))
    for k in range(n):
        prev_c = A[k] @ prev_c + c[k]
        prev_s = A[k] @ prev_s
        prev_s[:, NU * k : NU * k + NU] += B[k]
        const[k], sens[k] = prev_c, prev_s
    return _Condensed(const, sens, nominal)


class LTVMPC:
    """Condensed linear time-varying MPC over the kinematic bicycle (paper 002's tracking controller;
    formulation in the module docstring).

    Call :meth:`solve` once per control step; it warm-starts from its previous plan. Use :meth:`reset`
    after a discontinuity (a new scenario).
    """

    def __init__(self, params: BicycleParams | None = None, config: MPCConfig | None = None) -> None:
        self.params = params or BicycleParams()
        self.config = config or MPCConfig()
        self._plan: np.ndarray | None = None

    def reset(self) -> None:
        self._plan = None

    def solve(
        self,
        state: np.ndarray,
        reference: np.ndarray,
        previous_input: np.ndarray,
        obstacles: list[ObstacleForecast] | tuple[ObstacleForecast, ...] = (),
        road_bounds: tuple[float, float] | None = None,
        reference_inputs: np.ndarray | None = None,
    ) -> MPCSolution:
        """Plan N inputs from ``state`` tracking ``reference``.

        Args:
            state: (x, y, ψ, v) now.
            reference: (N+1, 4) reference states at steps 0..N.
            previous_input: the (a, δ) applied during the last step (steering-rate limit, Δu cost).
            obstacles: forecasts over the same horizon.
            road_bounds: (y_min, y_max) of the drivable area along a road running along x; the ego body
                stays inside it (soft).
            reference_inputs: (N, 2) inputs of the reference, the target of the input cost.
        """
        cfg, n = self.config, self.config.horizon
        state = np.asarray(state, np.float64)
        reference = np.asarray(reference, np.float64)
        if reference.shape != (n + 1, NX):
            raise ValueError(f"reference must be ({n + 1}, {NX}) for horizon {n}, got {reference.shape}")
        u_ref = np.zeros((n, NU)) if reference_inputs is None else np.asarray(reference_inputs, np.float64)
        plan = self._initial_plan(state, previous_input, u_ref)
        result = None
        for _ in range(cfg.sqp_iterations):
            nominal = euler_rollout(state, plan, cfg.dt, self.params.wheelbase)
            cond = _condense(nominal, plan, cfg.dt, self.params.wheelbase)
            P, q = self._cost(cond, reference, u_ref, np.asarray(previous_input, np.float64), len(obstacles))
            G, h = self._constraints(cond, plan, np.asarray(previous_input, np.float64), obstacles, road_bounds)
            result = solve_qp(P, q, G, h)
            plan = result.x[: NU * n].reshape(n, NU)
            plan = np.column_stack(
                [
                    np.clip(plan[:, 0], *self.params.accel_bounds),
                    np.clip(plan[:, 1], -self.params.max_steer, self.params.max_steer),
                ]
            )
            # The interior point solution sits strictly inside the bounds; clipping only removes rounding.
        assert result is not None  # MPCConfig checks sqp_iterations >= 1
        self._plan = plan
        states = euler_rollout(state, plan, cfg.dt, self.params.wheelbase)
        return MPCSolution(plan, states, result.x[NU * n :], result.status, result.iterations)

    def _initial_plan(self, state: np.ndarray, previous_input: np.ndarray, u_ref: np.ndarray) -> np.ndarray:
        """Inputs to linearise along: the previous plan shifted by one step, or the reference inputs.

        At standstill the linearised model loses the steering (lateral motion is second order in
        speed), so a stopped nominal would keep a car stuck behind an obstacle; a nominal that crawls
        below ``standstill_speed`` is replaced by the reference, which moves.
        """
        if self._plan is None:
            return u_ref.copy()
        plan = np.vstack([self._plan[1:], self._plan[-1:]])
        speeds = euler_rollout(state, plan, self.config.dt, self.params.wheelbase)[:, 3]
        if speeds.mean() < self.config.standstill_speed:
            return u_ref.copy()
        return plan

    def _cost(
        self, cond: _Condensed, ref: np.ndarray, u_ref: np.ndarray, u_prev: np.ndarray, n_obs: int
    ) -> tuple[np.ndarray, np.ndarray]:
        cfg, n = self.config, self.config.horizon
        nv = NU * n + n_obs + 1
        # Per-step state weight: position error in the reference's path frame, then heading and speed.
        psi = ref[1:, 2]
        c, s = np.cos(psi), np.sin(psi)
        Q = np.zeros((n, NX, NX))
        Q[:, 0, 0] = cfg.w_longitudinal * c**2 + cfg.w_lateral * s**2
        Q[:, 1, 1] = cfg.w_longitudinal * s**2 + cfg.w_lateral * c**2
        Q[:, 0, 1] = Q[:, 1, 0] = (cfg.w_longitudinal - cfg.w_lateral) * c * s
        Q[:, 2, 2] = cfg.w_heading
        Q[:, 3, 3] = cfg.w_speed
        Q[-1] *= cfg.terminal_factor
        err0 = cond.const - ref[1:]
        err0[:, 2] = (err0[:, 2] + np.pi) % (2 * np.pi) - np.pi
        QS = np.einsum("kij,kjm->kim", Q, cond.sens)
        H = np.einsum("kia,kib->ab", cond.sens, QS)
        g = np.einsum("kia,ki->a", QS, err0)
        # Input magnitude (towards the reference inputs) and input changes, u_{-1} = previous input.
        r_diag = np.tile([cfg.w_accel, cfg.w_steer], n)
        rd_diag = np.tile([cfg.w_accel_rate, cfg.w_steer_rate], n)
        Dm = np.eye(NU * n) - np.eye(NU * n, k=-NU)
        d0 = np.zeros(NU * n)
        d0[:NU] = u_prev
        H += np.diag(r_diag) + Dm.T @ (rd_diag[:, None] * Dm)
        g += -r_diag * u_ref.ravel() - Dm.T @ (rd_diag * d0)
        P = np.zeros((nv, nv))
        P[: NU * n, : NU * n] = H
        P[NU * n :, NU * n :] = cfg.slack_quadratic * np.eye(n_obs + 1)
        q = np.concatenate([g, np.full(n_obs + 1, cfg.slack_linear)])
        return P, q

    def _constraints(
        self,
        cond: _Condensed,
        plan: np.ndarray,
        u_prev: np.ndarray,
        obstacles: list[ObstacleForecast] | tuple[ObstacleForecast, ...],
        road_bounds: tuple[float, float] | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        p, cfg, n = self.params, self.config, self.config.horizon
        n_obs = len(obstacles)
        nv = NU * n + n_obs + 1
        rows, rhs = [], []
        eye = np.eye(NU * n)
        a_idx, d_idx = np.arange(0, NU * n, NU), np.arange(1, NU * n, NU)
        # Acceleration box; the steering box narrows with the nominal speed (lateral acceleration cap).
        steer_max = p.steer_limit(cond.nominal[:-1, 3])
        rows += [eye[a_idx], -eye[a_idx], eye[d_idx], -eye[d_idx]]
        rhs += [np.full(n, p.accel_bounds[1]), np.full(n, -p.accel_bounds[0]), steer_max, steer_max]
        # Steering rate: |δ_k - δ_{k-1}| <= rate·dt, with δ_{-1} the steering now.
        step = p.max_steer_rate * cfg.dt
        diff = eye[d_idx] - np.vstack([np.zeros(NU * n), eye[d_idx[:-1]]])
        base = np.zeros(n)
        base[0] = u_prev[1]
        rows += [diff, -diff]
        rhs += [step + base, step - base]
        # Speed never negative.
        rows.append(-cond.sens[:, 3, :])
        rhs.append(cond.const[:, 3])
        G_u = np.vstack(rows)
        G = np.hstack([G_u, np.zeros((len(G_u), n_obs + 1))])
        h = np.concatenate(rhs)
        extra_G, extra_h = self._soft_rows(cond, obstacles, road_bounds)
        # Slacks are non-negative.
        slack_rows = np.hstack([np.zeros((n_obs + 1, NU * n)), -np.eye(n_obs + 1)])
        G = np.vstack([G, extra_G, slack_rows])
        h = np.concatenate([h, extra_h, np.zeros(n_obs + 1)])
        assert G.shape[1] == nv
        return G, h

    def _centre_linearisation(self, cond: _Condensed) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Body centre at the nominal (N, 2), its Jacobian rows in U (N, 2, 2N) and the offset
        const - nominal so that c_k ≈ c̄_k + J_k (const_k + S_k U - z̄_k)."""
        lc = self.params.centre_offset
        zb = cond.nominal[1:]
        psi = zb[:, 2]
        centre = zb[:, :2] + lc * np.column_stack([np.cos(psi), np.sin(psi)])
        J = np.zeros((len(zb), 2, NX))
        J[:, 0, 0] = J[:, 1, 1] = 1.0
        J[:, 0, 2] = -lc * np.sin(psi)
        J[:, 1, 2] = lc * np.cos(psi)
        JS = np.einsum("kij,kjm->kim", J, cond.sens)
        offset = np.einsum("kij,kj->ki", J, cond.const - zb)
        return centre, JS, offset

    def _obstacle_function(self, centre: np.ndarray, ob: ObstacleForecast) -> tuple[np.ndarray, np.ndarray]:
        """g(c) = ‖E Rᵀ(c - o)‖_p - 1 at the ego centres (N, 2) and its gradient (N, 2).

        The superellipse (p-norm ball) with semi-axes 2^(1/p)·(sum of half extents) + margin covers the
        Minkowski sum of the two rectangles; p = 2 is an ellipse, larger p hugs the rectangle closer
        (less conservative, so a car can steer out from close behind a stopped one). Any p >= 1 keeps
        g convex.
        """
        p, cfg, n = self.params, self.config, self.config.horizon
        pw = cfg.obstacle_norm
        semi = 2.0 ** (1.0 / pw) * np.array([ob.half_length + p.length / 2, ob.half_width + p.width / 2])
        semi = semi + cfg.obstacle_margin
        rot = np.array([[np.cos(ob.heading), -np.sin(ob.heading)], [np.sin(ob.heading), np.cos(ob.heading)]])
        scaled = ((centre - np.asarray(ob.centres, np.float64)[1 : n + 1]) @ rot) / semi
        norm = np.sum(np.abs(scaled) ** pw, axis=1) ** (1.0 / pw)
        safe = np.maximum(norm, 1e-9)
        # d‖s‖_p/ds_i = sign(s_i)|s_i|^(p-1) / ‖s‖_p^(p-1); at the obstacle's centre push sideways.
        dir_local = np.sign(scaled) * np.abs(scaled) ** (pw - 1) / safe[:, None] ** (pw - 1)
        dir_local = np.where(norm[:, None] > 1e-9, dir_local, np.array([0.0, 1.0]))
        grad = (dir_local / semi) @ rot.T
        return norm - 1.0, grad

    def _soft_rows(
        self,
        cond: _Condensed,
        obstacles: list[ObstacleForecast] | tuple[ObstacleForecast, ...],
        road_bounds: tuple[float, float] | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        p, n = self.params, self.config.horizon
        n_obs = len(obstacles)
        nv = NU * n + n_obs + 1
        centre, JS, offset = self._centre_linearisation(cond)
        rows, rhs = [], []
        for j, ob in enumerate(obstacles):
            g, grad = self._obstacle_function(centre, ob)
            g0 = g + np.einsum("ki,ki->k", grad, offset)
            row = np.zeros((n, nv))
            row[:, : NU * n] = -np.einsum("ki,kim->km", grad, JS)
            row[:, NU * n + j] = -1.0
            rows.append(row)
            rhs.append(g0)
        if road_bounds is not None:
            lo, hi = road_bounds[0] + p.width / 2, road_bounds[1] - p.width / 2
            y = centre[:, 1] + offset[:, 1]
            for sign, bound in ((1.0, hi), (-1.0, -lo)):
                row = np.zeros((n, nv))
                row[:, : NU * n] = sign * JS[:, 1, :]
                row[:, -1] = -1.0
                rows.append(row)
                rhs.append(bound - sign * y)
        if not rows:
            return np.zeros((0, nv)), np.zeros(0)
        return np.vstack(rows), np.concatenate(rhs)
