"""Linear Kalman filter: hand-computed steps, dropouts, NaN rows, consistency and convergence."""

import numpy as np
import pytest

from uadlib.landing.kalman import KinematicKalmanFilter, LinearKalmanFilter


def test_one_step_by_hand():
    # x0 = [0, 1], P0 = I, dt = 1, Q = 0, R = 1, z = 2 (worked on paper):
    # predict x = [1, 1], P = [[2, 1], [1, 1]]; S = 3, K = [2/3, 1/3];
    # update x = [5/3, 4/3], P = [[2/3, 1/3], [1/3, 2/3]].
    kf = LinearKalmanFilter(F=[[1, 1], [0, 1]], H=[[1, 0]], Q=np.zeros((2, 2)), R=[[1.0]], x0=[0, 1], P0=np.eye(2))
    kf.predict()
    assert np.allclose(kf.x, [1, 1]) and np.allclose(kf.P, [[2, 1], [1, 1]])
    kf.update([2.0])
    assert np.allclose(kf.x, [5 / 3, 4 / 3])
    assert np.allclose(kf.P, [[2 / 3, 1 / 3], [1 / 3, 2 / 3]])


def test_missing_measurement_is_predict_only():
    kf = KinematicKalmanFilter(0.1, 2, "cv", 0.5, 0.05, x0=[1.0, 2.0, 0.3, -0.4], initial_std=0.2)
    x_before, p_before = kf.x.copy(), kf.P.copy()
    kf.step(None)
    assert np.allclose(kf.x, kf.F @ x_before)
    assert np.allclose(kf.P, kf.F @ p_before @ kf.F.T + kf.Q)
    kf.step(np.array([np.nan, np.nan]))  # all-NaN is also "no detection"
    assert np.trace(kf.P) > np.trace(p_before)


def test_nan_rows_equal_a_reduced_measurement():
    rng = np.random.default_rng(3)
    a = KinematicKalmanFilter(0.05, 3, "cv", 1.0, [0.1, 0.2, 0.3], x0=rng.normal(size=6), initial_std=1.0)
    b = LinearKalmanFilter(a.F, a.H[[0, 2]], a.Q, a.R[np.ix_([0, 2], [0, 2])], a.x, a.P)
    a.step(np.array([0.4, np.nan, -0.2]))
    b.step(np.array([0.4, -0.2]))
    assert np.allclose(a.x, b.x) and np.allclose(a.P, b.P)


def _simulate_cv(rng, n, dt, accel_std):
    """Piecewise-constant white-acceleration target, the filter's own model."""
    x = np.array([0.0, 1.0])
    out = []
    for _ in range(n):
        a = rng.normal(0, accel_std)
        x = np.array([x[0] + x[1] * dt + 0.5 * a * dt**2, x[1] + a * dt])
        out.append(x)
    return np.array(out)


def test_filter_is_consistent_on_its_own_model():
    """Average NEES of a 2-state filter on matching data must be close to 2 (fails if Q or R is off)."""
    rng = np.random.default_rng(0)
    dt, q, r, n = 0.05, 0.8, 0.1, 4000
    truth = _simulate_cv(rng, n, dt, q)
    kf = KinematicKalmanFilter(dt, 1, "cv", q, r, x0=truth[0], initial_std=0.5)
    nees = []
    for k in range(1, n):
        kf.step(truth[k, :1] + rng.normal(0, r, 1))
        e = kf.x - truth[k]
        nees.append(e @ np.linalg.solve(kf.P, e))
    assert 1.8 < np.mean(nees[100:]) < 2.2
    # A filter with a too small process noise is measurably overconfident.
    kf_bad = KinematicKalmanFilter(dt, 1, "cv", q / 10, r, x0=truth[0], initial_std=0.5)
    rng = np.random.default_rng(0)
    bad = []
    for k in range(1, n):
        kf_bad.step(truth[k, :1] + rng.normal(0, r, 1))
        e = kf_bad.x - truth[k]
        bad.append(e @ np.linalg.solve(kf_bad.P, e))
    assert np.mean(bad[100:]) > 3.0


def test_constant_acceleration_model_removes_the_lag_of_constant_velocity():
    dt, n, acc = 0.03, 400, np.array([0.4, -0.2])
    t = np.arange(n) * dt
    pos = 0.5 * acc * t[:, None] ** 2 + np.array([1.0, 0.5]) * t[:, None]
    rng = np.random.default_rng(1)
    cv = KinematicKalmanFilter(dt, 2, "cv", 0.2, 0.02, x0=pos[0], initial_std=1.0)
    ca = KinematicKalmanFilter(dt, 2, "ca", 0.2, 0.02, x0=pos[0], initial_std=1.0)
    for k in range(1, n):
        z = pos[k] + rng.normal(0, 0.02, 2)
        cv.step(z)
        ca.step(z)
    v_true = np.array([1.0, 0.5]) + acc * t[-1]
    assert np.linalg.norm(ca.velocity - v_true) < 0.05 < np.linalg.norm(cv.velocity - v_true)
    assert np.allclose(ca.acceleration, acc, atol=0.08)
    assert cv.acceleration is None


def test_dropouts_then_recovery_and_known_input():
    dt = 0.01
    kf = KinematicKalmanFilter(dt, 1, "cv", 0.05, 0.02, x0=[0.0, 0.0], initial_std=0.1, input_acceleration=True)
    a, x, v = 2.0, 0.0, 0.0
    rng = np.random.default_rng(2)
    traces = []
    for k in range(300):
        x, v = x + v * dt + 0.5 * a * dt**2, v + a * dt
        seen = not (100 <= k < 200)  # one second without measurements
        kf.step(np.array([x + rng.normal(0, 0.02)]) if seen else None, u=np.array([a]))
        traces.append(kf.P[0, 0])
    assert traces[199] > 4 * traces[99]  # uncertainty grows while blind
    assert traces[-1] < 0.5 * traces[199]  # and shrinks once measured again
    # The known input keeps the estimate on the accelerating truth despite a tiny process noise.
    assert abs(kf.position[0] - x) < 0.03 and abs(kf.velocity[0] - v) < 0.1


def test_reset_position_keeps_velocity():
    kf = KinematicKalmanFilter(0.1, 2, "cv", 0.5, 0.05, x0=[0, 0, 1.0, 2.0], initial_std=0.1)
    kf.reset_position([5.0, -1.0], 0.3)
    assert np.allclose(kf.position, [5, -1]) and np.allclose(kf.velocity, [1, 2])
    assert np.allclose(kf.P[:2, :2], 0.09 * np.eye(2)) and np.allclose(kf.P[:2, 2:], 0)


def test_bad_construction_and_inputs_raise():
    with pytest.raises(ValueError, match="model"):
        KinematicKalmanFilter(0.1, 2, "jerk", 0.5, 0.1)
    with pytest.raises(ValueError, match="constant-velocity"):
        KinematicKalmanFilter(0.1, 2, "ca", 0.5, 0.1, input_acceleration=True)
    with pytest.raises(ValueError, match="H must have shape"):
        LinearKalmanFilter(np.eye(2), np.eye(3), np.eye(2), np.eye(3), np.zeros(2), np.eye(2))
    kf = KinematicKalmanFilter(0.1, 2, "cv", 0.5, 0.1)
    with pytest.raises(ValueError, match="2 entries"):
        kf.update(np.zeros(3))
    with pytest.raises(ValueError, match="no G matrix"):
        kf.predict(u=np.zeros(2))
