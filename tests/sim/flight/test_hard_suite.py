"""The hard suite discriminates: with true boxes the drone reaches the goal on at least 30 points more
hard courses than with no detector at all, in both of Algorithm 1's modes (the study of docs/flight.md,
"The hard suite", in miniature: its first ten courses, exact depth).

Exact depth on geometry-only frames keeps this to a few minutes; the study flies SGBM on shaded frames
as well (``benchmarks/flight.py --suite hard``).
"""

from __future__ import annotations

import dataclasses

import pytest

from uadlib.sim.flight.course import make_course
from uadlib.sim.flight.loop import FlightConfig, drone_planner_config, simulate_flight
from uadlib.sim.flight.perception import FlightPerception, TruthDepth, TruthDetector
from uadlib.worlds.obstacles import StereoRig

SEEDS = range(10)  # the suite's first ten courses, not a chosen subset


def _goal_rate(recall: float, mode: str) -> tuple[float, list[str]]:
    outcomes = []
    for seed in SEEDS:
        config = FlightConfig(rig=StereoRig().scaled(320, 240), seed=seed)
        planner = dataclasses.replace(drone_planner_config(config.limits), mode=mode)
        perception = FlightPerception(TruthDetector(recall=recall), TruthDepth())
        outcomes.append(simulate_flight(make_course(seed, suite="hard"), perception, config, planner).outcome)
    return 100.0 * outcomes.count("goal") / len(outcomes), outcomes


@pytest.mark.parametrize("mode", ["paper", "robust"])
@pytest.mark.slow  # 20 flights among twenty-odd obstacles, about two minutes
def test_true_boxes_reach_the_goal_on_30_points_more_courses_than_depth_alone(mode):
    none, none_outcomes = _goal_rate(0.0, mode)
    boxes, box_outcomes = _goal_rate(1.0, mode)
    assert "collision" in none_outcomes
    assert boxes - none >= 30, f"{mode}: no detector {none_outcomes}, true boxes {box_outcomes}"
