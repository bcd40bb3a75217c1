"""A small dense convex QP solver (primal-dual interior point, Mehrotra predictor-corrector).

Solves   minimise ½ xᵀPx + qᵀx   subject to   Gx ≤ h

with P symmetric positive semi-definite. The MPC's problems are small (tens of variables, up to a few
hundred inequalities) and dense after condensing, so one Cholesky factorisation of the n×n reduced
system per iteration is cheap, and the interior point method reaches 1e-8 accuracy in 10-25
iterations whatever the active set, which first-order methods (projected gradient, ADMM) do not
promise. The method follows the standard primal-dual path-following scheme: with slacks s = h - Gx
and multipliers z, Newton steps on the perturbed KKT conditions

    Px + q + Gᵀz = 0,   Gx + s = h,   s∘z = σμ,   s, z ≥ 0,

where the centring σ = (μ_aff/μ)³ comes from an affine-scaling predictor step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class QPResult:
    """Solution and certificate of a QP.

    Attributes:
        x: primal solution (n,).
        z: inequality multipliers (m,), z ≥ 0, zero on inactive constraints.
        s: slacks h - Gx (m,).
        status: "optimal", or "max_iter" when the tolerances were not met (x is then the last iterate).
        iterations: interior point iterations used.
        objective: ½ xᵀPx + qᵀx.
    """

    x: np.ndarray
    z: np.ndarray
    s: np.ndarray
    status: str
    iterations: int
    objective: float


def _step_to_boundary(v: np.ndarray, dv: np.ndarray) -> float:
    """Largest α in (0, 1] keeping v + α dv ≥ 0."""
    neg = dv < 0
    if not np.any(neg):
        return 1.0
    return float(min(1.0, np.min(-v[neg] / dv[neg])))


def _reduced_inverse_factor(M: np.ndarray) -> np.ndarray:
    """L⁻¹ of the Cholesky factor of the reduced KKT matrix, so that M⁻¹ = L⁻ᵀL⁻¹.

    Near the solution z/s spans many orders of magnitude and rounding can make M numerically
    indefinite; a growing diagonal shift (a regularised Newton step) recovers a usable direction.
    """
    scale = float(np.abs(np.diag(M)).max())
    shift = 0.0
    for _ in range(8):
        try:
            return np.linalg.inv(np.linalg.cholesky(M + shift * np.eye(len(M))))
        except np.linalg.LinAlgError:
            shift = max(shift * 100.0, 1e-12 * scale)
    raise np.linalg.LinAlgError("solve_qp: reduced KKT matrix is not positive definite even after regularisation")


def _newton(
    G: np.ndarray,
    chol_inv: np.ndarray,
    rd: np.ndarray,
    rp: np.ndarray,
    s: np.ndarray,
    z: np.ndarray,
    rc: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton direction for residuals (rd, rp, rc), eliminating Δs and Δz:
    (P + Gᵀ(Z/S)G) Δx = -rd - GᵀS⁻¹(Z rp - rc), Δs = -rp - GΔx, Δz = S⁻¹(-rc - ZΔs)."""
    rhs = -rd - G.T @ ((z * rp - rc) / s)
    dx = chol_inv.T @ (chol_inv @ rhs)
    ds = -rp - G @ dx
    dz = (-rc - z * ds) / s
    return dx, ds, dz


def _check(P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray) -> None:
    n = q.shape[0]
    if P.shape != (n, n):
        raise ValueError(f"solve_qp: P must be ({n}, {n}) to match q, got {P.shape}")
    if G.ndim != 2 or G.shape[1] != n or h.shape != (G.shape[0],):
        raise ValueError(f"solve_qp: G must be (m, {n}) and h (m,), got {G.shape} and {h.shape}")
    for name, arr in (("P", P), ("q", q), ("G", G), ("h", h)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"solve_qp: {name} contains non-finite values")


def solve_qp(
    P: np.ndarray,
    q: np.ndarray,
    G: np.ndarray | None = None,
    h: np.ndarray | None = None,
    tol: float = 1e-8,
    max_iter: int = 60,
) -> QPResult:
    """Minimise ½ xᵀPx + qᵀx subject to Gx ≤ h (dense, convex).

    Tolerances are relative: the stationarity residual to 1 + |q|∞, the primal residual to 1 + |h|∞,
    and every complementarity product s_i z_i to 1e-2·(1 + |objective|) (strict, because near-degenerate
    constraints, active with a zero multiplier, converge like the square root of s∘z).
    """
    P = np.asarray(P, np.float64)
    q = np.asarray(q, np.float64).ravel()
    n = q.shape[0]
    G = np.zeros((0, n)) if G is None else np.asarray(G, np.float64)
    h = np.zeros(0) if h is None else np.asarray(h, np.float64).ravel()
    _check(P, q, G, h)
    P = (P + P.T) / 2
    # A whisper of regularisation keeps the reduced system definite when P is only semi-definite.
    reg = 1e-12 * max(1.0, float(np.abs(P).max(initial=0.0))) * np.eye(n)
    m = G.shape[0]
    if m == 0:
        x = np.linalg.solve(P + reg, -q)
        return QPResult(x, np.zeros(0), np.zeros(0), "optimal", 0, float(0.5 * x @ P @ x + q @ x))
    # Start from the least-squares compromise between the objective and Gx = h, then push s, z inside.
    x = np.linalg.solve(P + G.T @ G + reg, -q + G.T @ h)
    s = np.maximum(h - G @ x, 1.0)
    z = np.ones(m)
    q_scale, h_scale = 1.0 + np.abs(q).max(), 1.0 + np.abs(h).max()
    status = "max_iter"
    it = 0
    for it in range(1, max_iter + 1):
        rd = P @ x + q + G.T @ z
        rp = G @ x + s - h
        mu = float(s @ z) / m
        obj = float(0.5 * x @ P @ x + q @ x)
        if (
            np.abs(rd).max() <= tol * q_scale
            and np.abs(rp).max() <= tol * h_scale
            and float(np.max(s * z)) <= 1e-2 * tol * (1.0 + abs(obj))
        ):
            status = "optimal"
            it -= 1
            break
        chol_inv = _reduced_inverse_factor(P + reg + G.T @ ((z / s)[:, None] * G))
        dx, ds, dz = _newton(G, chol_inv, rd, rp, s, z, s * z)
        alpha = min(_step_to_boundary(s, ds), _step_to_boundary(z, dz))
        mu_aff = float((s + alpha * ds) @ (z + alpha * dz)) / m
        sigma = (mu_aff / mu) ** 3
        dx, ds, dz = _newton(G, chol_inv, rd, rp, s, z, s * z + ds * dz - sigma * mu)
        alpha = min(1.0, 0.99 * min(_step_to_boundary(s, ds), _step_to_boundary(z, dz)))
        x, s, z = x + alpha * dx, s + alpha * ds, z + alpha * dz
    return QPResult(x, z, s, status, it, float(0.5 * x @ P @ x + q @ x))


def kkt_residuals(P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray, res: QPResult) -> dict[str, float]:
    """Stationarity, primal infeasibility, dual infeasibility and complementarity of a solution
    (all zero at the exact optimum): a solver-independent optimality check."""
    x, z = res.x, res.z
    slack = h - G @ x
    return {
        "stationarity": float(np.abs(P @ x + q + G.T @ z).max()),
        "primal": float(max(0.0, -slack.min(initial=0.0))),
        "dual": float(max(0.0, -z.min(initial=0.0))),
        "complementarity": float(np.abs(z * slack).max(initial=0.0)),
    }
