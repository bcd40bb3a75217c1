"""Closed-loop landing simulation and its error report (the quantities of paper 004 Table 9)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from uadlib.landing.controller import LandingConfig, LandingController, LandingPhase
from uadlib.sim.landing.world import LandingSensorSpec, Platform, PlatformSpec, detect_platform, range_reading
from uadlib.worlds.quadrotor import Gust, PointMassQuadrotor, QuadrotorParams, WindField


@dataclass(frozen=True)
class LandingScenario:
    """Everything the world does; the controller's own settings are a :class:`LandingConfig`."""

    name: str = "nominal"
    duration_s: float = 60.0
    camera_period_steps: int = 3  # 33 Hz detector at the 100 Hz control rate
    start_offset_m: tuple[float, float] = (-1.0, 1.0)  # drone relative to the marker at t = 0
    start_altitude_m: float = 8.0
    # The approach starts from GNSS-based following: the vehicle already moves with the platform.
    start_with_platform_velocity: bool = True
    platform: PlatformSpec = field(default_factory=PlatformSpec)
    sensors: LandingSensorSpec = field(default_factory=LandingSensorSpec)
    vehicle: QuadrotorParams = field(default_factory=QuadrotorParams)
    wind_mean: tuple[float, float, float] = (0.5, -0.5, 0.0)
    turbulence_std: float = 0.3
    gusts: tuple[Gust, ...] = (Gust(12.0, 3.0, (0.0, 2.0, 0.0)),)
    seed: int = 0


def landing_scenarios() -> dict[str, LandingScenario]:
    """The named scenarios reported in docs/landing.md."""
    base = LandingScenario()
    return {
        "nominal": base,
        "varying_speed": replace(
            base,
            name="varying_speed",
            platform=PlatformSpec(speed_amplitude=0.5, speed_period_s=8.0, yaw_rate_deg_s=2.0),
        ),
        "accelerating": replace(base, name="accelerating", platform=PlatformSpec(speed_mean=0.5, speed_ramp=0.1)),
        "dropouts": replace(
            base, name="dropouts", sensors=LandingSensorSpec(dropout_prob=0.4, blackouts=((8.0, 9.5),))
        ),
        "gusts": replace(
            base,
            name="gusts",
            turbulence_std=0.8,
            gusts=(Gust(10.0, 2.0, (0.0, 4.0, 0.0)), Gust(16.0, 2.0, (-3.0, -3.0, 0.0))),
        ),
        "fast_platform": replace(base, name="fast_platform", platform=PlatformSpec(speed_mean=2.0)),
    }


@dataclass
class LandingResult:
    """Time series (``log``) and the summary errors (``metrics``) of one run."""

    scenario: LandingScenario
    log: dict[str, np.ndarray]
    metrics: dict[str, float]


_LOG_KEYS = (
    "t",
    "position",
    "velocity",
    "ref_position",
    "ref_velocity",
    "marker",
    "marker_velocity",
    "roll",
    "pitch",
    "phase",
    "source",
    "detected",
)


def simulate_landing(scenario: LandingScenario | None = None, config: LandingConfig | None = None) -> LandingResult:
    """Fly one landing; stops at touchdown (contact with the roof or the road) or after the duration."""
    sc = scenario or LandingScenario()
    cfg = config or LandingConfig(platform_height_m=sc.platform.height_m, mass=sc.vehicle.mass)
    rng = np.random.default_rng(sc.seed)
    dt, steps = cfg.dt, int(round(sc.duration_s / cfg.dt))
    platform = Platform(sc.platform)
    start = np.append(platform.marker_position() + sc.start_offset_m, sc.start_altitude_m)
    v0 = np.append(platform.velocity(), 0.0) if sc.start_with_platform_velocity else np.zeros(3)
    drone = PointMassQuadrotor(sc.vehicle, start, v0)
    ctrl = LandingController(cfg, start, v0)
    wind = WindField(sc.wind_mean, sc.turbulence_std, gusts=sc.gusts, seed=sc.seed + 1).series(np.arange(steps) * dt)
    s = sc.sensors
    att_noise = np.radians(s.attitude_noise_deg)
    log: dict[str, list] = {k: [] for k in _LOG_KEYS}
    touchdown = None
    for k in range(steps):
        t = k * dt
        roll_m, pitch_m = drone.roll + rng.normal(0, att_noise), drone.pitch + rng.normal(0, att_noise)
        dets = None
        if k % sc.camera_period_steps == 0:
            dets = detect_platform(platform, drone.position, drone.roll, drone.pitch, cfg.camera, s, t, rng)
        rng_m = range_reading(platform, drone.position, drone.roll, drone.pitch) + rng.normal(0, s.range_noise_m)
        nav = drone.position + rng.normal(0, s.nav_noise_std)
        force = ctrl.step(t, nav, roll_m, pitch_m, rng_m, dets)
        seen = -1 if dets is None else (dets["large"] is not None) + 2 * (dets["small"] is not None)
        record = {
            "t": t,
            "position": drone.position,
            "velocity": drone.velocity,
            "ref_position": ctrl.reference.state[:, 0],
            "ref_velocity": ctrl.reference.state[:, 1],
            "marker": platform.marker_position(),
            "marker_velocity": platform.velocity(),
            "roll": drone.roll,
            "pitch": drone.pitch,
            "phase": list(LandingPhase).index(ctrl.phase),
            "source": ctrl.source == "small",
            "detected": seen,
        }
        for key, value in record.items():
            log[key].append(np.array(value, copy=True))
        drone.step(force, dt, wind[k])
        platform.step(dt)
        on_roof = platform.on_roof(drone.position[:2])
        if drone.position[2] <= (sc.platform.height_m if on_roof else 0.0):
            touchdown = {
                "t": t + dt,
                "on_roof": on_roof,
                "error": drone.position[:2] - platform.marker_position(),
                "vz": drone.velocity[2],
            }
            break
    arrays = {key: np.asarray(v) for key, v in log.items()}
    return LandingResult(sc, arrays, landing_metrics(arrays, touchdown, ctrl.reacquisitions))


def landing_metrics(
    log: dict[str, np.ndarray], touchdown: dict | None, reacquisitions: int = 0, settle_s: float = 2.0
) -> dict[str, float]:
    """Table 9 quantities: reference-vs-actual tracking errors and vehicle-vs-marker deviations.

    Tracking errors are reported over the whole flight (the reference model starts at the vehicle's
    state, so there is no initial step to exclude) and over the descent alone. The visual
    deviations' maxima are taken from ``settle_s`` after the descent is first guided by the small
    marker (or after the descent starts if the marker was never used): the switch from the vehicle's
    centre to the marker is a step of the marker's offset, and the paper, too, reports the deviations
    after the initial phase.
    """
    t = log["t"]
    pos_err = np.linalg.norm(log["position"] - log["ref_position"], axis=1)
    vel_err = np.linalg.norm(log["velocity"] - log["ref_velocity"], axis=1)
    deviation = log["position"][:, :2] - log["marker"]
    descending = log["phase"] >= list(LandingPhase).index(LandingPhase.DESCEND)
    guided = np.flatnonzero(descending & log["source"].astype(bool))
    start = guided[0] if guided.size else (np.flatnonzero(descending)[0] if descending.any() else len(t) - 1)
    window = deviation[t >= min(t[start] + settle_s, t[-1])]
    desc = descending if descending.any() else np.ones_like(descending)
    frames = log["detected"][log["detected"] >= 0]
    landed = touchdown is not None and touchdown["on_roof"]
    error = touchdown["error"] if touchdown is not None else deviation[-1]
    return {
        "landed": float(landed),
        "touchdown_time_s": float(touchdown["t"]) if touchdown is not None else float("nan"),
        "touchdown_speed_mps": float(-touchdown["vz"]) if touchdown is not None else float("nan"),
        "landing_error_m": float(np.linalg.norm(error)),
        "final_error_x_m": float(abs(error[0])),
        "final_error_y_m": float(abs(error[1])),
        "max_position_tracking_error_m": float(pos_err.max()),
        "max_speed_tracking_error_mps": float(vel_err.max()),
        "max_position_tracking_error_descent_m": float(pos_err[desc].max()),
        "max_speed_tracking_error_descent_mps": float(vel_err[desc].max()),
        "max_deviation_x_m": float(np.abs(window[:, 0]).max()),
        "max_deviation_y_m": float(np.abs(window[:, 1]).max()),
        "detection_rate": float(np.mean(frames > 0)) if frames.size else 0.0,
        "small_marker_fraction": float(np.mean(log["source"])),
        "reacquisitions": float(reacquisitions),
    }
