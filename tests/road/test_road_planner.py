"""Lane and speed decisions of the local planner, and its pure-pursuit reference roll-out."""

import numpy as np

from uadlib.road.bicycle import BicycleParams
from uadlib.road.planner import LocalPlanner, PlannerConfig, RoadConfig
from uadlib.road.tracker import TrackEstimate

V = 50 / 3.6


def planner():
    return LocalPlanner(RoadConfig(), BicycleParams(), PlannerConfig(cruise_speed=V), horizon=25, dt=0.1)


def car(i, x, y, speed=0.0):
    return TrackEstimate(i, np.array([x, y]), np.array([speed, 0.0]), np.eye(2))


def test_free_road_keeps_lane_and_cruise_speed():
    pl = planner()
    plan = pl.plan(np.array([0.0, 0.0, 0.0, V]), [], 0.0)
    assert plan.target_lane == 0 and plan.target_speed == V
    assert np.allclose(plan.reference[:, 1], 0.0) and np.allclose(plan.reference[:, 3], V)


def test_stopped_car_ahead_triggers_a_lane_change_when_clear():
    pl = planner()
    ego = np.array([0.0, 0.0, 0.0, V])
    plan = pl.plan(ego, [car(0, 50.0, 0.0)], 0.0)
    assert plan.target_lane == 1
    # The roll-out steers towards lane 1 and stays within the lateral-acceleration cap.
    assert plan.reference[-1, 1] > 1.0
    lat = plan.reference[:-1, 3] ** 2 * np.tan(plan.reference_inputs[:, 1]) / 2.7
    assert np.abs(lat).max() <= BicycleParams().max_lateral_accel + 1e-9


def test_far_obstacle_does_not_trigger():
    pl = planner()
    plan = pl.plan(np.array([0.0, 0.0, 0.0, V]), [car(0, 150.0, 0.0)], 0.0)
    assert plan.target_lane == 0


def test_blocked_neighbour_lane_means_slow_down_and_wait():
    """A slower car just ahead in lane 1: the car keeps its lane and matches that car's speed."""
    pl = planner()
    ego = np.array([0.0, 0.0, 0.0, V])
    plan = pl.plan(ego, [car(0, 55.0, 0.0), car(1, 12.0, 3.5, 0.8 * V)], 0.0)
    assert plan.target_lane == 0 and pl.waiting_for == 1
    assert np.isclose(plan.target_speed, 0.8 * V)


def test_follow_speed_braking_curve():
    """Behind a stopped car the speed target is the comfortable braking curve sqrt(2·b·(gap - s0))."""
    pl = planner()
    c = pl.config
    ego = np.array([0.0, 0.0, 0.0, V])
    # Both lanes blocked by parked cars: no lane change, only the speed law.
    tracks = [car(0, 40.0, 0.0), car(1, 40.0, 3.5)]
    plan = pl.plan(ego, tracks, 0.0)
    gap = 40.0 - BicycleParams().centre_offset - (4.6 / 2 + c.obstacle_half_length)
    assert plan.target_lane == 0
    assert np.isclose(plan.target_speed, np.sqrt(2 * c.comfort_brake * (gap - c.standstill_gap)))


def test_returns_to_lane_zero_only_when_it_is_clear_far_enough():
    pl = planner()
    ego = np.array([100.0, 3.5, 0.0, V])
    pl.target_lane = 1
    slow_ahead = car(0, 100.0 + 80.0, 0.0, 0.5 * V)  # within s0 + return_time·v = 117 m
    assert pl.decide_lane(ego, [slow_ahead], 10.0) == 1
    assert pl.decide_lane(ego, [], 20.0) == 0


def test_hysteresis_holds_a_decision():
    pl = planner()
    ego = np.array([0.0, 0.0, 0.0, V])
    assert pl.decide_lane(ego, [car(0, 50.0, 0.0)], 0.0) == 1
    # The obstacle vanishes at once: the decision is held for hold_time, then lane 0 comes back.
    assert pl.decide_lane(ego, [], 0.5) == 1
    assert pl.decide_lane(ego, [], 0.5 + pl.config.hold_time) == 0
