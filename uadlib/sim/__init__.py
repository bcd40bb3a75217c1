"""The closed-loop simulations: an application flown or driven through a simulated world, one
subpackage per loop, each with its loop, perception stand-ins, metrics and plots.

``flight`` (paper 000's avoidance flight through the obstacle world, :mod:`uadlib.avoid`),
``pursuit`` (paper 001's visual servo chasing a drone, :mod:`uadlib.track`), ``road`` (the MPC
vehicle among moving obstacles, :mod:`uadlib.road`), ``landing`` (the landing controller on a
moving platform, :mod:`uadlib.landing`) and ``mission`` (the voxel-mapping mission,
:mod:`uadlib.mapping`). The renderers they fly through are in :mod:`uadlib.worlds`.

This package imports the applications; no application imports it. The names below load on first
use, so ``import uadlib.sim`` imports no loop and no application.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "uadlib.sim.flight.course": (
        "Course",
        "CourseConfig",
        "CourseFamily",
        "HARD_FAMILIES",
        "PresetPath",
        "SUITES",
        "make_course",
    ),
    "uadlib.sim.flight.loop": ("DroneLimits", "FlightConfig", "FlightResult", "simulate_flight"),
    "uadlib.sim.flight.perception": (
        "FlightPerception",
        "SGBMDepth",
        "TruthDepth",
        "TruthDetector",
        "image_perception",
    ),
    "uadlib.sim.flight.plots": ("plot_flight",),
    "uadlib.sim.flight.run": ("FlightReport", "fly_course"),
    "uadlib.sim.landing.loop": (
        "LandingResult",
        "LandingScenario",
        "landing_metrics",
        "landing_scenarios",
        "simulate_landing",
    ),
    "uadlib.sim.mission.loop": ("MissionConfig", "MissionLog", "mission_summary", "mission_variants", "run_mission"),
    "uadlib.sim.mission.plots": ("plot_missions",),
    "uadlib.sim.mission.world": ("MappingWorld",),
    "uadlib.sim.pursuit.loop": ("PursuitRun", "TruthBoxDetector", "simulate_pursuit"),
    "uadlib.sim.road.loop": ("RoadSimConfig", "RoadSimResult", "run_road_scenario"),
    "uadlib.sim.road.perception": ("SENSOR_PRESETS", "StereoSensorConfig"),
    "uadlib.sim.road.plots": ("plot_road_comparison", "plot_road_trajectories"),
    "uadlib.sim.road.scenarios": ("RoadScenario", "paper_road_scenario"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'uadlib.sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next look-up skips this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
