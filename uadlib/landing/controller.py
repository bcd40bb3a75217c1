"""Vision-guided landing on a moving platform: phase logic, estimation and RMSMC (paper 004).

One :class:`LandingController` step per control period turns the navigation fix, the measured
attitude, the range finder and (on camera frames) the detector's boxes of the large target (the
vehicle) and the small marker into a desired total force for the vehicle. The chain is the
paper's: pixel error -> metric error with attitude compensation (Eqs. 10-14) -> Kalman filter ->
reference model (Eqs. 24-25) -> sliding-mode controller (Eqs. 26-33), per axis.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from uadlib.landing.box_centre import box_ground_centre, rotated_half_extent
from uadlib.landing.kalman import KinematicKalmanFilter
from uadlib.landing.pixel_metric import DownwardCamera, compensate_range, corrected_height, pixel_to_ground_offset
from uadlib.landing.reference_model import ReferenceModel
from uadlib.landing.sliding_mode import SlidingModeController


class LandingPhase(str, Enum):
    ACQUIRE = "acquire"  # hover until the large target has been seen a few times
    TRACK = "track"  # follow the target at the approach height until aligned
    DESCEND = "descend"  # descend while aligned, pause while not
    REACQUIRE = "reacquire"  # target lost: climb back and keep following the prediction
    FINAL = "final"  # below the commit height: descend blind on the prediction to touchdown


@dataclass(frozen=True)
class LandingConfig:
    """Every tunable of the landing stack (heights are above the platform's top surface)."""

    dt: float = 0.01
    camera: DownwardCamera = field(default_factory=DownwardCamera)
    mass: float = 5.7
    gravity: float = 9.81
    platform_height_m: float = 1.5
    lateral_threshold_m: float = 0.7  # Section 2.6: beyond this the range beam misses the platform
    approach_height_m: float = 5.0
    switch_height_m: float = 4.0
    commit_height_m: float = 0.8
    reacquire_height_m: float = 5.0
    descent_rate: float = 0.5
    final_descent_rate: float = 0.7
    climb_rate: float = 0.5
    align_radius_m: float = 0.25
    align_time_s: float = 1.0
    descend_radius_m: float = 0.4
    loss_timeout_s: float = 1.0
    small_loss_timeout_s: float = 0.5
    acquire_hits: int = 3
    switch_hits: int = 3  # small-marker detections among the last five frames
    use_small_marker: bool = True
    marker_size_m: float = 0.5  # side of the square landing marker (paper: 50 cm pattern)
    platform_size_m: tuple[float, float] = (4.0, 1.8)  # vehicle roof, length x width
    reconstruct_truncated: bool = True  # False: drop boxes clipped by the image border
    truncation_margin_px: float = 0.5
    k_m1: tuple[float, float, float] = (9.0, 9.0, 1.0)
    k_m2: tuple[float, float, float] = (6.0, 6.0, 2.0)
    surface: tuple[float, float] = (2.0, 1.0)
    switching_gain: float = 2.0
    boundary_layer: float = 0.5
    max_reference_acceleration: tuple[float, float, float] = (1.5, 1.5, 1.0)  # m/s^2, shapes r
    max_gap_m: float = 1.0  # horizontal target-to-reference gap fed to the reference model
    nav_noise_std: tuple[float, float, float] = (0.02, 0.02, 0.05)
    drone_process_noise: float = 1.0
    target_model: str = "ca"  # "cv" or "ca" (see docs/landing.md for the comparison)
    target_process_noise: float = 0.3  # m/s^2 (cv) or m/s^3 (ca)
    pixel_noise_px: tuple[float, float] = (3.0, 1.0)  # assumed detector noise: large target, small marker
    measurement_floor_m: float = 0.005  # added in quadrature: navigation and attitude errors

    def __post_init__(self) -> None:
        positive = (
            "dt",
            "mass",
            "approach_height_m",
            "switch_height_m",
            "commit_height_m",
            "descent_rate",
            "final_descent_rate",
            "climb_rate",
            "align_radius_m",
            "loss_timeout_s",
            "max_gap_m",
        )
        bad = [name for name in positive if not getattr(self, name) > 0]
        if bad:
            raise ValueError(f"LandingConfig: {', '.join(bad)} must be positive")
        if not self.commit_height_m < self.approach_height_m:
            raise ValueError(
                f"LandingConfig: commit_height_m ({self.commit_height_m}) must be below "
                f"approach_height_m ({self.approach_height_m})"
            )
        if self.target_model not in ("cv", "ca"):
            raise ValueError(f"LandingConfig: target_model must be 'cv' or 'ca', got {self.target_model!r}")


class LandingController:
    """Landing on a moving platform (paper 004, Sections 2.6 and 3): phase logic, two Kalman filters
    (own state from the navigation fix, target from detections), reference model and RMSMC.

    ``step`` returns the desired world-frame force (N), gravity compensation included; see
    docs/landing.md for the phases and the target-switching rules.
    """

    def __init__(
        self, config: LandingConfig, initial_position: np.ndarray, initial_velocity: np.ndarray | None = None
    ) -> None:
        c = config
        self.config = c
        p0 = np.asarray(initial_position, float).reshape(3)
        v0 = np.zeros(3) if initial_velocity is None else np.asarray(initial_velocity, float).reshape(3)
        self.drone_kf = KinematicKalmanFilter(
            c.dt,
            3,
            "cv",
            c.drone_process_noise,
            c.nav_noise_std,
            x0=np.concatenate([p0, v0]),
            initial_std=0.1,
            input_acceleration=True,
        )
        self.target_kf: KinematicKalmanFilter | None = None
        self.reference = ReferenceModel(c.k_m1, c.k_m2, n_axes=3, mass=c.mass, state=np.stack([p0, v0], 1))
        self.smc = SlidingModeController(self.reference, c.surface, c.switching_gain, c.boundary_layer, c.mass)
        self.phase = LandingPhase.ACQUIRE
        self.source = "large"
        self.hover_xy = p0[:2].copy()
        self.height_setpoint = p0[2] - c.platform_height_m
        self.height_rate = 0.0
        self.last_fix_t = -np.inf
        self.aligned_since: float | None = None
        self.small_history: deque[bool] = deque(maxlen=5)
        self.hits = 0
        self.reacquisitions = 0
        self.last_accel = np.zeros(3)
        self.heading = 0.0

    # -- perception ---------------------------------------------------------------------------
    def _measure(
        self, name: str, box: np.ndarray, roll: float, pitch: float, range_m: float
    ) -> tuple[np.ndarray, float] | None:
        """Detection box -> (target position (x, y) in the world, h_c), or None if unusable.

        h_c follows the rule of Section 2.6. Where the paper converts the box centre's pixel error,
        the box edges are converted here (:func:`box_ground_centre`): the same for a small target,
        but free of perspective bias at low altitude, and a box clipped by the image border is still
        solved from its visible edges and the target's known size.
        """
        c = self.config
        h = float(compensate_range(range_m, roll, pitch))
        if self.target_kf is not None:
            lateral = float(np.linalg.norm(self.target_kf.position - self.drone_kf.position[:2]))
        else:
            centre = 0.5 * (np.asarray(box[:2]) + np.asarray(box[2:]))
            lateral = float(np.linalg.norm(pixel_to_ground_offset(centre, h, roll, pitch, c.camera)))
        h_c = max(float(corrected_height(h, c.platform_height_m, lateral, c.lateral_threshold_m)), 0.2)
        extent = None
        if c.reconstruct_truncated:
            size = (c.marker_size_m, c.marker_size_m) if name == "small" else c.platform_size_m
            extent = rotated_half_extent(size[0], size[1], self._target_heading())
        offset = box_ground_centre(box, h_c, roll, pitch, c.camera, extent, c.truncation_margin_px)
        return None if offset is None else (self.drone_kf.position[:2] + offset, h_c)

    def _target_heading(self) -> float:
        """Direction of the target's motion (the marker is square with the vehicle); 0 when slow."""
        if self.target_kf is not None and np.linalg.norm(self.target_kf.velocity) > 0.3:
            self.heading = float(np.arctan2(self.target_kf.velocity[1], self.target_kf.velocity[0]))
        return self.heading

    def _choose_source(self, t: float, detections: dict, height: float) -> str | None:
        """The large target, or the small marker once it is seen reliably below the switch height;
        when the preferred target has been missing for a while, whichever target is visible."""
        c = self.config
        self.small_history.append("small" in detections)
        preferred = "large"
        if c.use_small_marker and height < c.switch_height_m and sum(self.small_history) >= c.switch_hits:
            preferred = "small"
        if preferred in detections:
            return preferred
        other = "large" if preferred == "small" else "small"
        stale = t - self.last_fix_t > c.small_loss_timeout_s
        usable = c.use_small_marker or other == "large"
        if stale and usable and other in detections and self.phase != LandingPhase.FINAL:
            return other
        return None

    def _process_frame(self, t: float, detections: dict, roll: float, pitch: float, range_m: float) -> None:
        c = self.config
        height = self.drone_kf.position[2] - c.platform_height_m
        measured = {}
        for name, box in detections.items():
            result = None if box is None else self._measure(name, np.asarray(box, float), roll, pitch, range_m)
            if result is not None:
                measured[name] = result
        source = self._choose_source(t, measured, height)
        if source is None:
            return
        z, h_c = measured[source]
        metres_per_px = c.camera.sensor_error_per_pixel_mm()[0] * h_c / c.camera.focal_length_mm
        sigma = np.hypot(c.pixel_noise_px[source == "small"] * metres_per_px, c.measurement_floor_m)
        if self.target_kf is None:
            self.target_kf = KinematicKalmanFilter(
                c.dt,
                2,
                c.target_model,
                c.target_process_noise,
                sigma,
                # Prior: the target moves with the vehicle (the approach starts from following it).
                x0=np.concatenate([z, self.drone_kf.velocity[:2], np.zeros(2 if c.target_model == "ca" else 0)]),
                initial_std=np.concatenate([np.full(2, sigma), np.full(2 * (1 + (c.target_model == "ca")), 1.0)]),
            )
        elif source != self.source:
            self.target_kf.reset_position(z, sigma)  # the two targets' centres differ: re-seat, keep velocity
        self.target_kf.R = np.eye(2) * sigma**2
        self.target_kf.update(z)
        self.source = source
        self.last_fix_t = t
        self.hits += 1

    # -- guidance ------------------------------------------------------------------------------
    def horizontal_error(self) -> float:
        """Estimated horizontal distance between the vehicle and the tracked target (inf before a fix)."""
        if self.target_kf is None:
            return float("inf")
        return float(np.linalg.norm(self.target_kf.position - self.drone_kf.position[:2]))

    def _update_phase(self, t: float) -> None:
        c = self.config
        if self.phase == LandingPhase.ACQUIRE:
            if self.hits >= c.acquire_hits:
                self.phase = LandingPhase.TRACK
            return
        lost = t - self.last_fix_t > c.loss_timeout_s
        err = self.horizontal_error()
        if self.phase in (LandingPhase.TRACK, LandingPhase.DESCEND) and lost:
            self.phase, self.aligned_since = LandingPhase.REACQUIRE, None
            self.reacquisitions += 1
        elif self.phase == LandingPhase.REACQUIRE and not lost:
            self.phase = LandingPhase.TRACK
        elif self.phase == LandingPhase.TRACK:
            self.aligned_since = (
                (self.aligned_since if self.aligned_since is not None else t) if err < c.align_radius_m else None
            )
            if self.aligned_since is not None and t - self.aligned_since >= c.align_time_s:
                self.phase = LandingPhase.DESCEND
        elif self.phase == LandingPhase.DESCEND and self.height_setpoint <= c.commit_height_m:
            self.phase = LandingPhase.FINAL

    def _advance_height(self) -> None:
        """Move the height set-point (above the platform) at the phase's rate."""
        c = self.config
        if self.phase == LandingPhase.TRACK:
            gap = c.approach_height_m - self.height_setpoint
            rate = float(np.clip(gap / c.dt, -c.descent_rate, c.climb_rate))
        elif self.phase == LandingPhase.DESCEND:
            rate = -c.descent_rate if self.horizontal_error() < c.descend_radius_m else 0.0
        elif self.phase == LandingPhase.REACQUIRE:
            rate = c.climb_rate if self.height_setpoint < c.reacquire_height_m else 0.0
        elif self.phase == LandingPhase.FINAL:
            rate = -c.final_descent_rate  # continues below zero so that the vehicle makes contact
        else:
            rate = 0.0
        self.height_rate = rate
        self.height_setpoint += rate * c.dt

    def _command(self) -> np.ndarray:
        """Reference-model input r (3,): lag-compensated target position, limited to a flyable
        reference acceleration."""
        c = self.config
        if self.target_kf is None or self.phase == LandingPhase.ACQUIRE:
            xy, vxy, axy = self.hover_xy, np.zeros(2), None
        else:
            xy, vxy, axy = self.target_kf.position, self.target_kf.velocity, self.target_kf.acceleration
        position = np.append(xy, c.platform_height_m + self.height_setpoint)
        # Clip the horizontal gap: with the feed-forward the model then closes at k_m1 / k_m2 times
        # the clipped gap and enters the linear region without overshoot.
        gap = position[:2] - self.reference.state[:2, 0]
        norm = float(np.linalg.norm(gap))
        if norm > c.max_gap_m:
            position[:2] = self.reference.state[:2, 0] + gap * c.max_gap_m / norm
        velocity = np.append(vxy, self.height_rate)
        acceleration = None if axy is None else np.append(axy, 0.0)
        r = self.reference.ramp_command(position, velocity, acceleration)
        return self.reference.limit_command(r, c.max_reference_acceleration)

    def step(
        self,
        t: float,
        nav_position: np.ndarray,
        roll: float,
        pitch: float,
        range_m: float,
        detections: dict | None = None,
    ) -> np.ndarray:
        """One control period. ``detections`` (camera frames only) maps "large"/"small" to a box
        (u1, v1, u2, v2) in processed-image pixels from the image centre, or None. Returns the
        desired total force (world frame, N)."""
        c = self.config
        self.drone_kf.step(nav_position, self.last_accel)
        if self.target_kf is not None:
            self.target_kf.predict()
        if detections is not None:
            self._process_frame(t, detections, roll, pitch, range_m)
        self._update_phase(t)
        self._advance_height()
        r = self._command()
        state = np.stack([self.drone_kf.position, self.drone_kf.velocity], axis=1)
        u = self.smc.control(state, self.reference.state, r)
        self.reference.step(r, c.dt)
        self.last_accel = u / c.mass
        return u + np.array([0.0, 0.0, c.mass * c.gravity])
