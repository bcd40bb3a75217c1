"""The simulated quad-rotor (thrust split, hover, attitude lag, drag) and the gusty wind field."""

import numpy as np
import pytest

from uadlib.worlds.quadrotor import Gust, PointMassQuadrotor, QuadrotorParams, WindField, force_to_attitude


def test_force_to_attitude_inverts_the_thrust_split():
    p = QuadrotorParams()
    quad = PointMassQuadrotor(p, np.zeros(3))
    for force in ([5.0, -3.0, 60.0], [0.0, 0.0, 55.9], [-8.0, 2.0, 50.0]):
        quad.roll, quad.pitch, quad.thrust = force_to_attitude(np.array(force), p)
        assert np.allclose(quad.thrust_vector(), force)
    # Beyond the tilt limit the horizontal part is scaled down, the vertical part kept.
    roll, pitch, thrust = force_to_attitude(np.array([100.0, 0.0, 55.9]), p)
    assert np.isclose(pitch, np.radians(p.max_tilt_deg)) and np.isclose(thrust * np.cos(pitch), 55.9)


def test_hover_is_an_equilibrium_and_drag_pushes_downwind():
    p = QuadrotorParams()
    quad = PointMassQuadrotor(p, [0.0, 0.0, 3.0])
    for _ in range(200):
        quad.step(np.array([0.0, 0.0, p.mass * p.gravity]), 0.01)
    assert np.allclose(quad.position, [0, 0, 3]) and np.allclose(quad.velocity, 0)
    acc = quad.acceleration(np.array([2.0, 0.0, 0.0]))
    assert np.isclose(acc[0], p.drag_coefficient * 2.0 / p.mass)


def test_attitude_follows_a_first_order_lag():
    p = QuadrotorParams(attitude_time_constant=0.1)
    quad = PointMassQuadrotor(p, np.zeros(3))
    force = np.array([p.mass * p.gravity * np.tan(0.2), 0.0, p.mass * p.gravity])
    for _ in range(10):  # one time constant
        quad.step(force, 0.01)
    assert np.isclose(quad.pitch, 0.2 * (1 - np.exp(-1.0)), rtol=1e-9)


def test_wind_gust_shape_and_turbulence_level():
    t = np.arange(0, 1000, 0.01)
    wind = WindField(
        mean=(1.0, 0.0, 0.0),
        turbulence_std=0.5,
        correlation_time_s=1.0,
        gusts=(Gust(10.0, 2.0, (0.0, 3.0, 0.0)),),
        seed=4,
    ).series(t)
    calm = WindField(gusts=(Gust(10.0, 2.0, (0.0, 3.0, 0.0)),)).series(t)
    assert np.isclose(calm[np.searchsorted(t, 11.0), 1], 3.0)  # peak at mid-gust
    assert np.allclose(calm[t < 10.0], 0) and np.allclose(calm[t > 12.01], 0)
    assert np.isclose(wind[:, 0].mean(), 1.0, atol=0.1) and np.isclose(wind[:, 2].std(), 0.5, rtol=0.15)
    with pytest.raises(ValueError):
        WindField(turbulence_std=-1.0)
