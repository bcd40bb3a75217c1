"""Closed-loop landing on a moving platform (paper 004 Table 9 targets), seeded scenarios, and the
error report on a hand-made log."""

from dataclasses import replace

import numpy as np
import pytest

from uadlib.landing.controller import LandingConfig, LandingPhase
from uadlib.sim.landing.loop import landing_metrics, landing_scenarios, simulate_landing


@pytest.fixture(scope="module")
def nominal():
    return simulate_landing(landing_scenarios()["nominal"])


def test_nominal_landing_meets_table9(nominal):
    m = nominal.metrics
    assert m["landed"] == 1.0
    assert m["landing_error_m"] <= 0.12  # paper: final landing error 0.11 m
    assert m["max_position_tracking_error_m"] <= 0.36  # paper: 0.356 m
    assert m["touchdown_speed_mps"] < 1.0
    # The landing error is the vehicle-to-marker distance at contact, recomputed from the log.
    last = nominal.log["position"][-1, :2] - nominal.log["marker"][-1]
    assert np.linalg.norm(last) < m["landing_error_m"] + 0.02


def test_nominal_runs_the_phases_in_order_and_lands_on_the_marker(nominal):
    phases = nominal.log["phase"]
    phase_order = (LandingPhase.ACQUIRE, LandingPhase.TRACK, LandingPhase.DESCEND, LandingPhase.FINAL)
    order = [list(LandingPhase).index(p) for p in phase_order]
    firsts = [np.flatnonzero(phases == p)[0] for p in order]
    assert firsts == sorted(firsts)
    assert np.all(np.diff(phases) >= 0)  # nominal: no re-acquisition, phases only advance
    # The large target guides the approach, the small marker the touchdown.
    assert not nominal.log["source"][0] and nominal.log["source"][-1]
    switch = np.flatnonzero(nominal.log["source"])[0]
    assert nominal.log["position"][switch, 2] - 1.5 < 4.0 + 0.1
    # Every tracking error is measured against the reference model, which starts at the vehicle.
    assert np.allclose(nominal.log["ref_position"][0], nominal.log["position"][0], atol=0.05)


def test_dropouts_trigger_a_reacquisition_and_still_land():
    result = simulate_landing(landing_scenarios()["dropouts"])
    m = result.metrics
    assert m["reacquisitions"] >= 1  # the 1.5 s blackout during the descent
    assert m["landed"] == 1.0 and m["landing_error_m"] <= 0.12
    # During the blackout the height set-point climbs back (REACQUIRE) instead of descending blind.
    t, z = result.log["t"], result.log["ref_position"][:, 2]
    window = (t > 9.0) & (t < 9.6)
    assert np.any(np.diff(z[window]) > 0)


def test_large_target_alone_cannot_finish_the_landing():
    """The vehicle overflows the view below ~3 m, so without the small marker the descent stalls."""
    sc = replace(landing_scenarios()["nominal"], duration_s=30.0)
    m = simulate_landing(sc, LandingConfig(use_small_marker=False)).metrics
    assert m["landed"] == 0.0 and m["reacquisitions"] >= 1
    assert m["small_marker_fraction"] == 0.0


def test_same_seed_same_flight():
    a = simulate_landing(replace(landing_scenarios()["gusts"], duration_s=3.0))
    b = simulate_landing(replace(landing_scenarios()["gusts"], duration_s=3.0))
    assert np.array_equal(a.log["position"], b.log["position"])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["nominal", "accelerating", "dropouts", "gusts", "fast_platform"])
def test_scenarios_over_seeds(name):
    errors = [simulate_landing(replace(landing_scenarios()[name], seed=s)).metrics for s in range(10)]
    assert all(m["landed"] == 1.0 for m in errors)
    assert max(m["landing_error_m"] for m in errors) <= 0.12
    assert max(m["max_position_tracking_error_m"] for m in errors) <= 0.36


def test_landing_metrics_on_a_hand_made_log():
    n = 5
    log = {
        "t": np.arange(n) * 1.0,
        "position": np.array([[0, 0, 5], [0.1, 0, 4], [0.2, 0.1, 3], [0.3, 0.0, 2], [0.4, 0.0, 1.5]], float),
        "velocity": np.zeros((n, 3)),
        "ref_position": np.array([[0, 0, 5], [0.1, 0, 4], [0.0, 0.1, 3], [0.3, 0.0, 2], [0.4, 0.0, 1.5]], float),
        "ref_velocity": np.zeros((n, 3)) + [0.1, 0, 0],
        "marker": np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.3, 0.0], [0.35, 0.0]]),
        "phase": np.array([0, 1, 2, 2, 4]),
        "source": np.array([False, False, True, True, True]),
        "detected": np.array([1, -1, 0, 2, -1]),
    }
    touchdown = {"t": 4.0, "on_roof": True, "error": np.array([0.05, 0.0]), "vz": -0.6}
    m = landing_metrics(log, touchdown, reacquisitions=2, settle_s=0.0)
    assert m["landed"] == 1.0 and np.isclose(m["landing_error_m"], 0.05)
    assert np.isclose(m["max_position_tracking_error_m"], 0.2) and np.isclose(m["max_speed_tracking_error_mps"], 0.1)
    assert np.isclose(m["max_deviation_y_m"], 0.1) and np.isclose(m["max_deviation_x_m"], 0.05)
    assert np.isclose(m["detection_rate"], 2 / 3) and m["reacquisitions"] == 2.0
    assert LandingPhase.DESCEND == list(LandingPhase)[2]
