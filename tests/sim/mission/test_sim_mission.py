"""The simulated mission of Section 3: the vehicle climbs over the building and never enters an
occupied voxel; without the avoidance it hits the building."""

import numpy as np
import pytest

from uadlib.sim.mission.loop import MissionConfig, run_mission
from uadlib.sim.mission.plots import plot_missions

RUNS = {
    "both": {},
    "vision": {"use_radar": False},
    "radar": {"use_vision": False},
}


@pytest.fixture(scope="module")
def missions():
    return {name: (MissionConfig(**kw), run_mission(MissionConfig(**kw))) for name, kw in RUNS.items()}


@pytest.mark.parametrize("name", sorted(RUNS))
def test_mission_climbs_over_and_stays_clear(missions, name):
    cfg, log = missions[name]
    b = cfg.building
    assert log.completed and not log.collided
    assert not log.in_occupied_voxel.any()
    assert b.distance(log.position).min() > 1.0  # never closer than 1 m to the true building
    # The climb started before the building and the vehicle was above the roof over it.
    first = np.flatnonzero(log.avoiding)[0]
    assert log.position[first, 1] < b.lo[1]
    over = (log.position[:, 1] >= b.lo[1]) & (log.position[:, 1] <= b.hi[1])
    assert over.any() and log.position[over, 2].min() > b.hi[2]
    expected = {"both": {"radar", "vision"}, "vision": {"vision"}, "radar": {"radar"}}[name]
    assert {s for step in log.triggered_by for s in step} <= expected
    assert log.position[-1, 2] == pytest.approx(0.0, abs=0.05)  # landed
    assert np.hypot(*log.position[-1, :2]) < 1.0  # back at the take-off point


def test_vision_trigger_distance_matches_roi_depth(missions):
    cfg, log = missions["vision"]
    first = np.flatnonzero(log.avoiding)[0]
    gap = cfg.building.lo[1] - log.position[first, 1]
    assert cfg.vision_depth_m - 1.0 <= gap <= cfg.vision_depth_m + 0.5


def test_without_avoidance_it_collides():
    log = run_mission(MissionConfig(avoidance=False))
    assert log.collided and not log.completed
    assert log.position[:, 2].max() < 12.0


def test_plot(missions, tmp_path):
    pytest.importorskip("matplotlib")
    cfg, _ = missions["both"]
    out = tmp_path / "mission.png"
    plot_missions({k: v[1] for k, v in missions.items()}, cfg, str(out))
    assert out.stat().st_size > 10_000
