"""Kinematic bicycle: analytic turning circle, yaw rate, lateral acceleration, linearisation."""

import numpy as np
import pytest

from uadlib.road.bicycle import BicycleParams, KinematicBicycle, derivative, euler_step, jacobians


@pytest.mark.parametrize("delta", [0.05, 0.2, -0.35])
def test_constant_steer_drives_the_analytic_circle(delta):
    model = KinematicBicycle()
    L, v = model.params.wheelbase, 8.0
    radius = L / np.tan(abs(delta))
    states = model.simulate(np.array([0.0, 0.0, 0.0, v]), np.tile([0.0, delta], (400, 1)), 0.02)
    # Starting at the origin heading +x, the centre is on the y axis on the turning side.
    centre = np.array([0.0, np.sign(delta) * radius])
    dist = np.linalg.norm(states[:, :2] - centre, axis=1)
    assert np.allclose(dist, radius, rtol=1e-6)
    assert np.isclose(model.turning_radius(delta), radius)
    # Heading advances at the yaw rate v tan δ / L.
    assert np.isclose(states[-1, 2], 400 * 0.02 * v * np.tan(delta) / L, rtol=1e-9)
    assert np.isclose(model.yaw_rate(v, delta), v * np.tan(delta) / L)
    assert np.isclose(model.lateral_acceleration(v, delta), v**2 / radius * np.sign(delta))


def test_straight_and_braking():
    model = KinematicBicycle()
    z = model.simulate(np.array([0.0, 1.0, 0.3, 10.0]), np.tile([-2.0, 0.0], (100, 1)), 0.01)
    assert np.isclose(z[-1, 3], 8.0)
    travelled = 10.0 * 1.0 - 0.5 * 2.0 * 1.0**2
    assert np.allclose(z[-1, :2], [travelled * np.cos(0.3), 1.0 + travelled * np.sin(0.3)])
    assert model.turning_radius(0.0) == float("inf")


def test_speed_never_negative_and_inputs_clipped():
    model = KinematicBicycle(BicycleParams(max_steer=0.4, accel_bounds=(-5.0, 2.0)))
    z = model.step(np.array([0.0, 0.0, 0.0, 1.0]), np.array([-100.0, 0.0]), 1.0)
    assert z[3] == 0.0
    u = model.clip_input(np.array([9.0, 1.2]))
    assert np.allclose(u, [2.0, 0.4])
    u = model.clip_input(np.array([0.0, 0.3]), previous_steer=0.0, dt=0.1)
    assert np.isclose(u[1], model.params.max_steer_rate * 0.1)


def test_steer_limit_caps_lateral_acceleration():
    p = BicycleParams(max_lateral_accel=3.0)
    for v in (5.0, 15.0, 25.0):
        lim = float(p.steer_limit(v))
        assert lim <= p.max_steer
        assert v**2 * np.tan(lim) / p.wheelbase <= 3.0 + 1e-9
    assert float(p.steer_limit(0.5)) == p.max_steer


def test_jacobians_match_finite_differences():
    rng = np.random.default_rng(0)
    L = 2.7
    for _ in range(5):
        z = rng.normal(size=4) * [10, 10, 1, 5] + [0, 0, 0, 10]
        u = rng.normal(size=2) * [1, 0.2]
        A, B = jacobians(z, u, L)
        eps = 1e-6
        A_fd = np.column_stack(
            [(derivative(z + eps * e, u, L) - derivative(z - eps * e, u, L)) / (2 * eps) for e in np.eye(4)]
        )
        B_fd = np.column_stack(
            [(derivative(z, u + eps * e, L) - derivative(z, u - eps * e, L)) / (2 * eps) for e in np.eye(2)]
        )
        assert np.allclose(A, A_fd, atol=1e-6) and np.allclose(B, B_fd, atol=1e-6)


def test_euler_step_matches_derivative():
    z, u = np.array([1.0, 2.0, 0.4, 12.0]), np.array([0.5, -0.1])
    assert np.allclose(euler_step(z, u, 0.1, 2.7), z + 0.1 * derivative(z, u, 2.7))


def test_body_centre_and_params_validation():
    model = KinematicBicycle(BicycleParams(length=4.0, rear_overhang=1.0))
    assert np.allclose(model.body_centre(np.array([0.0, 0.0, np.pi / 2, 0.0])), [0.0, 1.0])
    with pytest.raises(ValueError, match="max_steer"):
        BicycleParams(max_steer=2.0)
    with pytest.raises(ValueError, match="accel_bounds"):
        BicycleParams(accel_bounds=(1.0, 2.0))
