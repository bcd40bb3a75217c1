"""The hard suite discriminates: true boxes reach the goal on clearly more hard courses than no detector
at all (the study of docs/flight.md, "The hard suite", in miniature).

Exact depth on geometry-only frames keeps this to about a minute; the study itself flies SGBM on
shaded frames (``benchmarks/flight.py --suite hard``).
"""

from __future__ import annotations

import pytest

from uadlib.sim.flight.course import make_course
from uadlib.sim.flight.loop import FlightConfig, simulate_flight
from uadlib.sim.flight.perception import FlightPerception, TruthDepth, TruthDetector
from uadlib.worlds.obstacles import StereoRig

SEEDS = range(6)


def _outcomes(recall: float) -> list[str]:
    outcomes = []
    for seed in SEEDS:
        config = FlightConfig(rig=StereoRig().scaled(320, 240), seed=seed)
        perception = FlightPerception(TruthDetector(recall=recall), TruthDepth())
        outcomes.append(simulate_flight(make_course(seed, suite="hard"), perception, config).outcome)
    return outcomes


@pytest.mark.slow
def test_true_boxes_reach_the_goal_where_depth_alone_does_not():
    none, boxes = _outcomes(0.0), _outcomes(1.0)
    gained = boxes.count("goal") - none.count("goal")
    # At least 2 of 6 courses: 33 points, above the study's 30-point bar (1 of 6 would be 17).
    assert gained >= 2, f"no detector {none}, true boxes {boxes}"
    assert "collision" in none
