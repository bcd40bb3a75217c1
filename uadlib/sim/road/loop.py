"""Closed-loop road hazard avoidance: perception -> tracking -> planning -> MPC -> bicycle model.

One control step (``control_dt``): the stereo sensor detects the obstacle vehicles ahead and the
tracker filters them (cars beside and behind the host, outside the forward camera's view, come from
an ideal blind-spot sensor, as on production cars: the comparison is about the forward vision); the
local planner picks a lane and speed and rolls out a pure-pursuit reference; the MPC plans with the
tracked obstacles' constant-velocity forecasts as constraints, and its first input drives the plant
(RK4 over ``substeps`` sub-steps). Collisions are checked on the true rectangles at every sub-step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from uadlib.road.bicycle import BicycleParams, KinematicBicycle
from uadlib.road.mpc import LTVMPC, MPCConfig, ObstacleForecast
from uadlib.road.planner import LocalPlanner, PlannerConfig
from uadlib.road.tracker import ObstacleTracker, TrackEstimate
from uadlib.sim.road.metrics import comparison_stats, rectangle_corners, separation
from uadlib.sim.road.perception import SENSOR_PRESETS, StereoSensor, StereoSensorConfig
from uadlib.sim.road.scenarios import RoadScenario


@dataclass(frozen=True)
class RoadSimConfig:
    control_dt: float = 0.1
    substeps: int = 2
    params: BicycleParams = field(default_factory=BicycleParams)
    mpc: MPCConfig = field(default_factory=MPCConfig)
    forecast_window: tuple[float, float] = (-25.0, 110.0)  # tracks considered, x relative to the ego
    # Cars outside the camera's view within this distance come from an ideal blind-spot sensor (0: off).
    blind_spot_range: float = 60.0


@dataclass
class RoadSimResult:
    """Logs of one run, sampled at the control rate (clearance at the sub-step rate)."""

    scenario: RoadScenario
    perception: str
    t: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    target_lane: np.ndarray
    target_speed: np.ndarray
    obstacle_centres: np.ndarray
    clearance: np.ndarray
    qp_failures: int
    solve_time: float
    params: BicycleParams

    @property
    def collided(self) -> bool:
        return bool(np.any(self.clearance <= 0.0))

    @property
    def min_clearance(self) -> float:
        return float(self.clearance.min())

    def series(self) -> dict[str, np.ndarray]:
        """The compared signals: speed (km/h), lateral acceleration (m/s²), front-wheel angle (deg),
        yaw rate (deg/s) as in paper 002, plus the longitudinal acceleration (m/s²) behind the speed
        fluctuations and two measures of how jittery the commands are: jerk (m/s³) and steering rate
        (deg/s), one sample shorter."""
        v, a, delta = self.states[:, 3], self.inputs[:, 0], self.inputs[:, 1]
        L = self.params.wheelbase
        dt = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0
        return {
            "speed_kmh": v * 3.6,
            "lateral_accel": v**2 * np.tan(delta) / L,
            "steer_deg": np.degrees(delta),
            "yaw_rate_deg": np.degrees(v * np.tan(delta) / L),
            "accel": a.copy(),
            "jerk": np.diff(a) / dt,
            "steer_rate_deg": np.degrees(np.diff(delta)) / dt,
        }

    def stats(self) -> dict[str, dict[str, float]]:
        return comparison_stats(self.series())


def _truth_tracks(scenario: RoadScenario, t: float) -> list[TrackEstimate]:
    centres = scenario.obstacle_centres(t)[0]
    return [
        TrackEstimate(i, centres[i], np.array([ob.speed, 0.0]), np.zeros((2, 2)))
        for i, ob in enumerate(scenario.obstacles)
    ]


def _with_blind_spot(
    tracks: list[TrackEstimate],
    scenario: RoadScenario,
    t: float,
    ego: np.ndarray,
    sensor: StereoSensor,
    max_range: float,
) -> list[TrackEstimate]:
    """Camera tracks, with the cars outside the camera's field of view (beside and behind the host)
    reported exactly, as a blind-spot radar would; ``max_range`` 0 turns that sensor off."""
    if max_range <= 0 or not scenario.obstacles:
        return tracks
    truth = _truth_tracks(scenario, t)
    centres = np.array([tr.position for tr in truth])
    blind = ~sensor.in_angle(ego, centres) & (np.linalg.norm(centres - ego[:2], axis=1) <= max_range)
    blind_ids = {tr.track_id for tr, b in zip(truth, blind) if b}
    return [tr for tr in tracks if tr.track_id not in blind_ids] + [tr for tr, b in zip(truth, blind) if b]


def _forecasts(tracks: list[TrackEstimate], ego: np.ndarray, cfg: RoadSimConfig, half: tuple[float, float]):
    n, dt = cfg.mpc.horizon, cfg.mpc.dt
    steps = np.arange(n + 1)[:, None] * dt
    lo, hi = cfg.forecast_window
    out = []
    for tr in tracks:
        if lo <= tr.position[0] - ego[0] <= hi:
            out.append(ObstacleForecast(tr.position + steps * tr.velocity, 0.0, half[0], half[1]))
    return out


def _make_sensor(perception: str | StereoSensorConfig | None, seed: int) -> tuple[str, StereoSensor | None]:
    """(label, sensor); no sensor means ground-truth obstacle states."""
    if perception is None or perception == "truth":
        return "truth", None
    if isinstance(perception, str):
        if perception not in SENSOR_PRESETS:
            raise ValueError(f"perception must be one of {sorted(SENSOR_PRESETS)} or 'truth', got {perception!r}")
        return perception, StereoSensor(SENSOR_PRESETS[perception], np.random.default_rng(seed))
    return "custom", StereoSensor(perception, np.random.default_rng(seed))


def run_road_scenario(
    scenario: RoadScenario,
    perception: str | StereoSensorConfig | None = "clean",
    seed: int = 0,
    config: RoadSimConfig | None = None,
    planner: PlannerConfig | None = None,
) -> RoadSimResult:
    """Simulate one scenario.

    Args:
        perception: "clean" or "noisy" (``SENSOR_PRESETS``), a sensor configuration, or None/"truth"
            for exact obstacle states (no sensor, no tracker).
        seed: seeds the sensor noise.
    """
    cfg = config or RoadSimConfig()
    label, sensor = _make_sensor(perception, seed)
    tracker = ObstacleTracker()
    model = KinematicBicycle(cfg.params)
    mpc = LTVMPC(cfg.params, cfg.mpc)
    pcfg = planner or PlannerConfig(cruise_speed=scenario.cruise_speed)
    local = LocalPlanner(scenario.road, cfg.params, pcfg, cfg.mpc.horizon, cfg.mpc.dt)
    n_steps = int(round(scenario.duration / cfg.control_dt))
    ego = np.array([0.0, scenario.road.lane_centre(scenario.start_lane), 0.0, scenario.cruise_speed])
    u = np.zeros(2)
    ids = np.arange(len(scenario.obstacles))
    half = (scenario.obstacles[0].length / 2, scenario.obstacles[0].width / 2) if scenario.obstacles else (0, 0)
    logs: dict[str, list[Any]] = {k: [] for k in ("t", "x", "u", "lane", "vt")}
    fine_states, fine_t = [ego.copy()], [0.0]
    failures, solve_time = 0, 0.0
    for step in range(n_steps):
        t = step * cfg.control_dt
        if sensor is None:
            tracks = _truth_tracks(scenario, t)
        else:
            tracker.predict(cfg.control_dt if step else 0.0)
            centres = scenario.obstacle_centres(t)[0]
            tracker.update(sensor.observe(ego, centres, ids), t, visible=partial(sensor.in_view, ego))
            tracks = _with_blind_spot(tracker.estimates(), scenario, t, ego, sensor, cfg.blind_spot_range)
        plan = local.plan(ego, tracks, t)
        t0 = time.perf_counter()
        sol = mpc.solve(
            ego, plan.reference, u, _forecasts(tracks, ego, cfg, half), scenario.road.bounds, plan.reference_inputs
        )
        solve_time += time.perf_counter() - t0
        failures += sol.status != "optimal"
        u = model.clip_input(sol.inputs[0], previous_steer=u[1], dt=cfg.control_dt)
        for k, v in zip(("t", "x", "u", "lane", "vt"), (t, ego.copy(), u.copy(), plan.target_lane, plan.target_speed)):
            logs[k].append(v)
        for sub in range(cfg.substeps):
            ego = model.step(ego, u, cfg.control_dt / cfg.substeps)
            fine_states.append(ego.copy())
            fine_t.append(t + (sub + 1) * cfg.control_dt / cfg.substeps)
    clearance = _clearance(scenario, model, np.array(fine_t), np.array(fine_states))
    t_arr = np.array(logs["t"])
    return RoadSimResult(
        scenario=scenario,
        perception=label,
        t=t_arr,
        states=np.array(logs["x"]),
        inputs=np.array(logs["u"]),
        target_lane=np.array(logs["lane"]),
        target_speed=np.array(logs["vt"]),
        obstacle_centres=scenario.obstacle_centres(t_arr),
        clearance=clearance,
        qp_failures=failures,
        solve_time=solve_time,
        params=cfg.params,
    )


def _clearance(scenario: RoadScenario, model: KinematicBicycle, t: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Separating-axis gap (T, n_obstacles) between the true ego and obstacle rectangles."""
    p = model.params
    ego = rectangle_corners(model.body_centre(states), states[:, 2], p.length, p.width)
    if not scenario.obstacles:
        return np.full((len(t), 0), np.inf)
    cols = []
    centres = scenario.obstacle_centres(t)
    for j, ob in enumerate(scenario.obstacles):
        corners = rectangle_corners(centres[:, j], np.zeros(len(t)), ob.length, ob.width)
        cols.append(separation(ego, corners))
    return np.stack(cols, axis=1)
