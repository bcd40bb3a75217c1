"""LTV-MPC: reference tracking, input bounds, steering rate, lateral-acceleration cap, obstacles."""

import numpy as np
import pytest

from uadlib.road.bicycle import BicycleParams, KinematicBicycle
from uadlib.road.mpc import LTVMPC, MPCConfig, ObstacleForecast, euler_rollout
from uadlib.sim.road.metrics import rectangle_corners, separation


def straight_reference(z, speed, cfg):
    n = cfg.horizon
    ref = np.zeros((n + 1, 4))
    ref[:, 0] = z[0] + speed * cfg.dt * np.arange(n + 1)
    ref[:, 3] = speed
    return ref


def closed_loop(z0, speed, steps, obstacles=(), params=None, config=None, road=None):
    params = params or BicycleParams()
    model, mpc = KinematicBicycle(params), LTVMPC(params, config)
    cfg = mpc.config
    z, u = np.array(z0, float), np.zeros(2)
    states, inputs, sols = [z], [], []
    for k in range(steps):
        obs = [ObstacleForecast(o(k * cfg.dt, cfg), 0.0, 2.3, 0.925) for o in obstacles]
        sol = mpc.solve(z, straight_reference(z, speed, cfg), u, obs, road)
        u = sol.inputs[0]
        z = model.step(z, u, cfg.dt)
        states.append(z)
        inputs.append(u)
        sols.append(sol)
    return np.array(states), np.array(inputs), sols


def test_tracks_a_straight_reference():
    states, inputs, sols = closed_loop([0.0, 2.0, 0.1, 10.0], 15.0, 120)
    assert all(s.status == "optimal" for s in sols)
    assert abs(states[-1, 1]) < 0.02 and abs(states[-1, 2]) < 0.005
    assert abs(states[-1, 3] - 15.0) < 0.05


def test_input_and_rate_bounds_hold():
    p = BicycleParams(accel_bounds=(-3.0, 1.0), max_steer_rate=0.3, max_lateral_accel=2.0)
    cfg = MPCConfig()
    states, inputs, _ = closed_loop([0.0, 3.0, 0.0, 5.0], 25.0, 80, params=p, config=cfg)
    tol = 1e-7
    assert inputs[:, 0].max() <= 1.0 + tol and inputs[:, 0].min() >= -3.0 - tol
    assert np.isclose(inputs[:10, 0], 1.0, atol=1e-3).all()  # far below the set speed: full throttle
    rates = np.abs(np.diff(np.concatenate([[0.0], inputs[:, 1]])))
    assert rates.max() <= 0.3 * cfg.dt + tol
    # The steering cap follows the speed the MPC predicted with, so check it at the applied speed.
    lat = states[:-1, 3] ** 2 * np.tan(np.abs(inputs[:, 1])) / p.wheelbase
    assert lat.max() <= 2.0 * 1.05


def test_plan_is_consistent_with_prediction():
    mpc = LTVMPC()
    z = np.array([0.0, 1.0, 0.0, 12.0])
    sol = mpc.solve(z, straight_reference(z, 12.0, mpc.config), np.zeros(2))
    assert np.allclose(sol.states, euler_rollout(z, sol.inputs, mpc.config.dt, mpc.params.wheelbase))
    assert sol.states.shape == (mpc.config.horizon + 1, 4) and sol.inputs.shape == (mpc.config.horizon, 2)


def _gap_to_parked(states, centre, p):
    model = KinematicBicycle(p)
    ego = rectangle_corners(model.body_centre(states), states[:, 2], p.length, p.width)
    other = rectangle_corners(np.tile(centre, (len(states), 1)), np.zeros(len(states)), 4.6, 1.85)
    return separation(ego, other)


def test_parked_car_overlapping_the_reference_is_passed():
    """The reference line clips a parked car (1 m lateral offset, less than a car width); the MPC
    alone has to swerve around it."""
    p = BicycleParams()
    centre = np.array([60.0, -1.0])

    def parked(t, cfg):
        return np.tile(centre, (cfg.horizon + 1, 1))

    states, _, sols = closed_loop([0.0, 0.0, 0.0, 12.0], 12.0, 90, [parked], p, road=(-1.75, 5.25))
    assert _gap_to_parked(states, centre, p).min() > 0.2
    assert states[-1, 0] > centre[0] + 20  # it got past
    assert max(s.slacks[0] for s in sols) < 1e-3  # the obstacle constraint never had to give
    # It moved left of the car, stayed on the road, and came back towards the reference.
    assert states[:, 1].max() > 1.2 and states[:, 1].max() < 5.25 - p.width / 2 + 0.05
    assert abs(states[-1, 1]) < 0.5


def test_parked_car_dead_ahead_stops_the_car():
    """Straight behind an obstacle the linearised constraint only says "do not advance": the MPC
    brakes to a stop without contact (going around is the planner's decision)."""
    p = BicycleParams()
    centre = np.array([50.0, 0.0])

    def parked(t, cfg):
        return np.tile(centre, (cfg.horizon + 1, 1))

    states, _, _ = closed_loop([0.0, 0.0, 0.0, 12.0], 12.0, 90, [parked], p, road=(-1.75, 1.75))
    assert _gap_to_parked(states, centre, p).min() > 0.0
    # Braked from 12 m/s to a crawl at the constraint boundary (it may creep, never touch).
    assert states[-1, 3] < 0.5 and states[-1, 0] - states[-20, 0] < 1.0


def test_moving_obstacle_ahead_is_followed_or_passed_without_contact():
    p = BicycleParams()

    def slow_car(t, cfg):
        steps = t + cfg.dt * np.arange(cfg.horizon + 1)
        return np.column_stack([35.0 + 6.0 * steps, np.zeros_like(steps)])

    # A wall of road edges leaves no room to pass: the MPC has to brake behind the slow car.
    states, _, _ = closed_loop([0.0, 0.0, 0.0, 15.0], 15.0, 100, [slow_car], p, road=(-1.75, 1.75))
    t = np.arange(len(states)) * 0.1
    model = KinematicBicycle(p)
    ego = rectangle_corners(model.body_centre(states), states[:, 2], p.length, p.width)
    other = rectangle_corners(np.column_stack([35.0 + 6.0 * t, np.zeros_like(t)]), np.zeros_like(t), 4.6, 1.85)
    assert separation(ego, other).min() > 0.0
    assert abs(states[-1, 3] - 6.0) < 1.0  # settled to the leader's speed


def test_reference_shape_is_checked():
    mpc = LTVMPC(config=MPCConfig(horizon=10))
    with pytest.raises(ValueError, match=r"\(11, 4\)"):
        mpc.solve(np.zeros(4), np.zeros((5, 4)), np.zeros(2))
    with pytest.raises(ValueError, match="horizon"):
        MPCConfig(horizon=0)
