"""Closed-loop road hazard avoidance (paper 002's simulation): no collision in any scenario."""

import numpy as np
import pytest

from uadlib.sim.road.loop import run_road_scenario
from uadlib.sim.road.scenarios import ObstacleVehicle, RoadScenario, paper_road_scenario

# The first 18 s hold the hard part: slowing for the stopped car while the slower car in lane 1 blocks
# the way out, merging in behind it, passing, and moving back.
SHORT = 18.0


# one scenario (~5 s) runs by default, the other three with -m slow
@pytest.mark.parametrize(
    ("speed_kmh", "perception"),
    [
        (50.0, "clean"),
        *(pytest.param(v, p, marks=pytest.mark.slow) for v, p in ((70.0, "clean"), (50.0, "noisy"), (70.0, "noisy"))),
    ],
)
def test_short_scenario_has_no_collision(speed_kmh, perception):
    result = run_road_scenario(paper_road_scenario(speed_kmh, duration=SHORT), perception, seed=0)
    assert not result.collided
    assert result.min_clearance > 0.3
    assert result.qp_failures <= 2
    # It went round the stopped car (which sits ten cruise-seconds ahead) and came back to lane 0.
    stopped = result.scenario.obstacles[0]
    assert result.states[-1, 0] > stopped.x0 + 20
    assert result.target_lane.max() == 1 and result.target_lane[-1] == 0
    # Speed stays in a sane band: slowed for the blocked lane change, never stopped.
    v = result.states[:, 3]
    assert v.max() <= result.scenario.cruise_speed * 1.02 and v.min() > 0.4 * result.scenario.cruise_speed


def test_series_and_stats_are_consistent():
    result = run_road_scenario(paper_road_scenario(50.0, duration=6.0), "clean", seed=1)
    series, stats = result.series(), result.stats()
    assert set(series) == {"speed_kmh", "lateral_accel", "steer_deg", "yaw_rate_deg", "accel", "jerk", "steer_rate_deg"}
    v, delta = result.states[:, 3], result.inputs[:, 1]
    assert np.allclose(series["lateral_accel"], v**2 * np.tan(delta) / result.params.wheelbase)
    assert np.allclose(series["yaw_rate_deg"], np.degrees(v * np.tan(delta) / result.params.wheelbase))
    assert np.array_equal(series["accel"], result.inputs[:, 0])
    assert np.allclose(series["jerk"], np.diff(result.inputs[:, 0]) / 0.1)
    for name, values in series.items():
        assert stats[name]["peak"] == pytest.approx(np.abs(values).max())
        assert stats[name]["std"] == pytest.approx(np.std(values))


def test_collision_is_detected():
    """The checker itself: a parked car in the lane with perception switched to a blind sensor."""
    from uadlib.sim.road.perception import StereoSensorConfig

    scenario = RoadScenario("blind", 10.0, 8.0, (ObstacleVehicle(x0=40.0, lane=0, speed=0.0),))
    blind = StereoSensorConfig(max_range=1.5)  # nothing is ever in range
    result = run_road_scenario(scenario, blind, seed=0)
    assert result.collided and result.min_clearance <= 0


def test_seeded_runs_repeat():
    a = run_road_scenario(paper_road_scenario(50.0, duration=4.0), "noisy", seed=5)
    b = run_road_scenario(paper_road_scenario(50.0, duration=4.0), "noisy", seed=5)
    assert np.array_equal(a.states, b.states)


@pytest.mark.slow
@pytest.mark.parametrize("speed_kmh", [50.0, 70.0])
@pytest.mark.parametrize("perception", ["truth", "clean", "noisy"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_full_scenario_has_no_collision(speed_kmh, perception, seed):
    result = run_road_scenario(paper_road_scenario(speed_kmh), perception, seed=seed)
    assert not result.collided and result.min_clearance > 0.3
    # Both overtakes done: past the slow car at the end and back in lane 0 or on the way there.
    slow = result.obstacle_centres[-1, 2]
    assert result.states[-1, 0] > slow[0]
