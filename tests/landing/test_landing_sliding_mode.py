"""Reference model (unit DC gain, analytic step response) and the RMSMC (Eqs. 26-33): sigma' = -eta f,
V' <= 0 outside the boundary layer under bounded disturbances, convergence on simulated plants."""

import numpy as np
import pytest

from uadlib.landing.reference_model import ReferenceModel
from uadlib.landing.sliding_mode import SlidingModeController, smooth_sign
from uadlib.worlds.quadrotor import PointMassQuadrotor, QuadrotorParams


def test_br_gives_unit_dc_gain_for_any_mass():
    ref = ReferenceModel(k_m1=[1.0, 4.0, 9.0], k_m2=[2.0, 1.0, 6.0], n_axes=3, mass=[0.5, 5.7, 30.0])
    assert np.allclose(ref.B_r, [[0, 1.0], [0, 4.0], [0, 9.0]])  # B_r = [0, k_m1]
    assert np.allclose(ref.dc_gain(), 1.0)
    assert np.allclose(ref.A_r[1], [[0, 1], [-4.0, -1.0]])


def test_step_response_matches_the_closed_form():
    # Critically damped (k_m2^2 = 4 k_m1): Pos_m(t) = r (1 - e^{-w t} (1 + w t)), w = sqrt(k_m1).
    w, dt = 2.0, 0.01
    ref = ReferenceModel(w**2, 2 * w)
    t = np.arange(1, 501) * dt
    pos = np.array([ref.step([1.5], dt)[0, 0] for _ in t])
    assert np.allclose(pos, 1.5 * (1 - np.exp(-w * t) * (1 + w * t)), atol=1e-7)
    assert pos.max() <= 1.5 + 1e-9  # no overshoot at zeta = 1
    # Underdamped gains do overshoot: the shape follows k_m1, k_m2.
    under = ReferenceModel(4.0, 0.8)
    assert max(under.step([1.0], dt)[0, 0] for _ in range(400)) > 1.2


def test_ramp_command_removes_the_tracking_lag():
    dt, v, a = 0.01, np.array([1.0, -0.5]), np.array([0.0, 0.3])
    lagging = ReferenceModel(1.0, 2.0, n_axes=2)
    exact = ReferenceModel(1.0, 2.0, n_axes=2)

    def target(t):
        return v * t + 0.5 * a * t**2, v + a * t

    for k in range(3000):
        p, vel = target(k * dt)
        lagging.step(p, dt)  # plain position command
        exact.step(exact.ramp_command(p, vel, a), dt)
    # The command is held over each step, so the model sits half a step behind the target.
    p, vel = target(3000 * dt - dt / 2)
    assert np.allclose(exact.state[:, 0], p, atol=1e-3) and np.allclose(exact.state[:, 1], vel, atol=1e-3)
    # Without feed-forward the model trails a ramp by (k_m2 / k_m1) v.
    assert np.isclose(lagging.state[0, 0], p[0] - 2.0 * v[0], atol=0.02)


def test_limit_command_bounds_the_reference_acceleration():
    ref = ReferenceModel(9.0, 6.0, n_axes=3, state=np.array([[0, 1.0], [0, 0], [0, -1.0]]))
    r = ref.limit_command(np.array([10.0, 0.1, -10.0]), 2.5)
    accel = ref.derivative(ref.state, r)[:, 1]
    assert np.allclose(accel, [2.5, 0.9, -2.5])  # the middle axis was inside the limit: unchanged
    assert np.isclose(r[1], 0.1)


def _controller(n=3):
    ref = ReferenceModel([1.0, 4.0, 9.0][:n], [2.0, 4.0, 6.0][:n], n_axes=n, mass=5.7)
    smc = SlidingModeController(
        ref,
        surface=[[2.0, 1.0], [1.0, 0.5], [3.0, 2.0]][:n],
        switching_gain=[2.0, 3.0, 1.5][:n],
        boundary_layer=[0.5, 0.2, 0.1][:n],
        mass=5.7,
    )
    return ref, smc


def test_equivalent_control_holds_sigma_and_switching_term_gives_eq33():
    ref, smc = _controller()
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, x_r, r = rng.normal(size=(3, 2)), rng.normal(size=(3, 2)), rng.normal(size=3)
        x_r_dot = ref.derivative(x_r, r)

        def sigma_dot(u, x=x, x_r_dot=x_r_dot):
            x_dot = np.stack([x[:, 1], u / 5.7], axis=1)
            return np.einsum("ni,ni->n", smc.S, x_dot - x_r_dot)

        assert np.allclose(sigma_dot(smc.equivalent_control(x, x_r, r)), 0.0, atol=1e-12)
        sigma = smc.sliding_variable(x, x_r)
        eta, delta = smc.switching_gain, smc.boundary_layer
        assert np.allclose(sigma_dot(smc.control(x, x_r, r)), -eta * sigma / (np.abs(sigma) + delta))
        v_dot = sigma * sigma_dot(smc.control(x, x_r, r))
        assert np.allclose(v_dot, -eta * sigma**2 / (np.abs(sigma) + delta)) and np.all(v_dot <= 0)


def _simulate(seed, dist_frac, plant_mass=5.7, steps=6000, dt=1e-3):
    """Double-integrator plants (3 axes) under the RMSMC with bounded disturbances d(t).

    Returns sigma, V' (evaluated in continuous time at every sample) and the bound."""
    rng = np.random.default_rng(seed)
    ref, smc = _controller()
    D = dist_frac * smc.switching_gain / smc.S[:, 1]  # |s_vel d| <= dist_frac * eta
    freqs, phases = rng.uniform(0.2, 3.0, (4, 3)), rng.uniform(0, 2 * np.pi, (4, 3))
    x = np.zeros((3, 2))
    x[:, 0] = rng.choice([-1.0, 1.0], 3) * rng.uniform(1.0, 2.0, 3)  # |sigma(0)| >= s_pos > bound
    ref.reset(np.zeros((3, 2)))
    r = rng.normal(0, 3.0, 3)
    sig, vdot = [], []
    for k in range(steps):
        t = k * dt
        if k % 2000 == 0:
            r = rng.normal(0, 3.0, 3)
        d = D * np.clip(np.sin(freqs * t + phases).sum(0) / 2.0, -1, 1)
        u = smc.control(x, ref.state, r)
        acc = u / plant_mass + d
        sigma = smc.sliding_variable(x, ref.state)
        x_dot = np.stack([x[:, 1], acc], axis=1)
        s_dot = np.einsum("ni,ni->n", smc.S, x_dot - ref.derivative(ref.state, r))
        sig.append(sigma)
        vdot.append(sigma * s_dot)
        x = np.stack([x[:, 0] + x[:, 1] * dt + 0.5 * acc * dt**2, x[:, 1] + acc * dt], axis=1)
        ref.step(r, dt)
    return np.array(sig), np.array(vdot), smc.ultimate_bound(D), x, ref.state


@pytest.mark.parametrize("seed", [0, 1, *(pytest.param(s, marks=pytest.mark.slow) for s in range(2, 6))])
def test_lyapunov_derivative_nonpositive_outside_the_boundary_layer(seed):
    sig, vdot, bound, x, x_r = _simulate(seed, dist_frac=0.6, steps=8000)
    outside = np.abs(sig) > bound
    assert outside[0].all()  # the initial errors start outside the layer on every axis
    assert np.all(vdot[outside] <= 1e-9)
    assert (~outside).any(axis=0).all()  # every axis reaches the layer
    # Once inside the layer the trajectory stays there (up to the integration step).
    first_in = np.argmax(~outside, axis=0)
    for axis in range(3):
        assert np.all(np.abs(sig[first_in[axis] :, axis]) <= bound[axis] * 1.05 + 1e-6)


def test_without_disturbance_the_sliding_variable_converges_and_position_follows():
    sig, vdot, bound, x, x_r = _simulate(0, dist_frac=0.0, steps=8000)
    assert np.all(bound == 0)
    assert np.all(vdot <= 1e-9)
    assert np.all(np.abs(sig[-1]) < 1e-3)
    assert np.allclose(x, x_r, atol=5e-3)


def test_ultimate_bound_needs_eta_above_the_disturbance():
    _, smc = _controller()
    assert np.allclose(smc.ultimate_bound(0.0), 0.0)
    with pytest.raises(ValueError, match="switching gain"):
        smc.ultimate_bound(10.0)


def test_smooth_sign_and_bad_parameters():
    assert np.allclose(smooth_sign(np.array([-1.0, 0.0, 3.0]), 1.0), [-0.5, 0.0, 0.75])
    ref = ReferenceModel(1.0, 2.0)
    with pytest.raises(ValueError, match="surface"):
        SlidingModeController(ref, surface=(1.0, 0.0))
    with pytest.raises(ValueError, match="k_m1"):
        ReferenceModel(-1.0, 2.0)
    with pytest.raises(ValueError, match="one per axis"):
        ReferenceModel([1.0, 2.0], 2.0, n_axes=3)
    with pytest.raises(ValueError, match="shape"):
        SlidingModeController(ref).control(np.zeros((2, 2)), np.zeros((1, 2)), np.zeros(1))


def test_rmsmc_flies_the_quadrotor_to_a_set_point_in_wind():
    """Convergence on the point-mass quad-rotor (attitude lag, drag, tilt limit) in a steady wind."""
    params = QuadrotorParams()
    dt = 0.01
    quad = PointMassQuadrotor(params, [0.0, 0.0, 5.0])
    ref = ReferenceModel(
        (1.0, 1.0, 1.0), (2.0, 2.0, 2.0), n_axes=3, mass=params.mass, state=np.stack([quad.position, quad.velocity], 1)
    )
    smc = SlidingModeController(ref, (2.0, 1.0), 2.0, 0.5, params.mass)
    target = np.array([3.0, -2.0, 6.0])
    wind = np.array([2.0, 1.0, 0.0])  # ~0.2 m/s^2 of drag disturbance at rest
    errs = []
    for _ in range(1500):
        u = smc.control(np.stack([quad.position, quad.velocity], 1), ref.state, target)
        ref.step(target, dt)
        quad.step(u + [0, 0, params.mass * params.gravity], dt, wind)
        errs.append(np.linalg.norm(quad.position - ref.state[:, 0]))
    assert np.linalg.norm(quad.position - target) < 0.05
    assert max(errs) < 0.3  # the reference is tracked throughout, not only at the end
