"""The dense interior point QP solver against brute-force active-set enumeration and KKT conditions."""

import itertools

import numpy as np
import pytest

from uadlib.road.qp import kkt_residuals, solve_qp


def brute_force(P, q, G, h):
    """Exact optimum of a small strictly convex QP: try every active set (at most n constraints),
    solve its equality-constrained KKT system, keep the best feasible point."""
    n = len(q)
    best = None
    for k in range(n + 1):
        for act in itertools.combinations(range(len(h)), k):
            Ga = G[list(act)]
            K = np.block([[P, Ga.T], [Ga, np.zeros((k, k))]])
            try:
                sol = np.linalg.solve(K, np.concatenate([-q, h[list(act)]]))
            except np.linalg.LinAlgError:
                continue
            x = sol[:n]
            if np.all(G @ x <= h + 1e-9):
                f = 0.5 * x @ P @ x + q @ x
                if best is None or f < best[0]:
                    best = (f, x)
    return best


def random_problem(rng, n, m):
    A = rng.standard_normal((n, n))
    P = A @ A.T + 0.1 * np.eye(n)
    q = 3 * rng.standard_normal(n)
    G = rng.standard_normal((m, n))
    # Feasible by construction: a random point satisfies every constraint with margin.
    x_feasible = rng.standard_normal(n)
    h = np.maximum(rng.standard_normal(m) + 0.5, G @ x_feasible + 0.1)
    return P, q, G, h


def test_matches_brute_force_on_small_problems():
    rng = np.random.default_rng(7)
    for _ in range(120):
        n, m = int(rng.integers(1, 5)), int(rng.integers(1, 7))
        P, q, G, h = random_problem(rng, n, m)
        res = solve_qp(P, q, G, h)
        f_best, x_best = brute_force(P, q, G, h)
        assert res.status == "optimal"
        assert np.allclose(res.x, x_best, atol=1e-6)
        assert np.isclose(res.objective, f_best, atol=1e-8)


def test_kkt_on_larger_problem():
    rng = np.random.default_rng(1)
    n, m = 60, 200
    A = rng.standard_normal((n, n))
    P, q = A @ A.T, rng.standard_normal(n)
    G, h = rng.standard_normal((m, n)), rng.random(m)
    res = solve_qp(P, q, G, h)
    r = kkt_residuals(P, q, G, h, res)
    assert res.status == "optimal" and res.iterations < 30
    assert r["stationarity"] < 1e-7 and r["primal"] < 1e-9 and r["dual"] == 0.0
    assert r["complementarity"] < 1e-8
    assert np.sum(res.z > 1e-6) > 0  # some constraints are active


def test_box_qp_has_closed_form():
    """Separable P: the solution is the unconstrained minimiser clipped to the box."""
    d = np.array([2.0, 1.0, 4.0])
    q = np.array([-6.0, 1.0, -2.0])
    G = np.vstack([np.eye(3), -np.eye(3)])
    h = np.array([1.0, 1.0, 1.0, 1.0, 0.5, 1.0])
    res = solve_qp(np.diag(d), q, G, h)
    assert np.allclose(res.x, np.clip(-q / d, [-1, -0.5, -1], [1, 1, 1]), atol=1e-8)


def test_unconstrained_and_semidefinite():
    P = np.array([[2.0, 0.0], [0.0, 0.0]])  # flat along x2, bounded by the constraints
    q = np.array([-2.0, -1.0])
    G = np.array([[0.0, 1.0]])
    res = solve_qp(P, q, G, np.array([3.0]))
    assert np.allclose(res.x, [1.0, 3.0], atol=1e-7)
    free = solve_qp(np.eye(2), np.array([1.0, -2.0]))
    assert np.allclose(free.x, [-1.0, 2.0]) and free.status == "optimal"


def test_input_validation():
    with pytest.raises(ValueError, match="P must be"):
        solve_qp(np.eye(3), np.ones(2))
    with pytest.raises(ValueError, match="G must be"):
        solve_qp(np.eye(2), np.ones(2), np.ones((3, 3)), np.ones(3))
    with pytest.raises(ValueError, match="non-finite"):
        solve_qp(np.eye(2), np.array([np.nan, 0.0]))
