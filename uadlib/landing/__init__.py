"""Landing on a moving platform (paper 004), vehicle side; numpy only, no torch.

Pixel-error to metric-error conversion with attitude compensation and its Tables 7-8 reproductions,
the ground centre of a (possibly clipped) target box, a linear Kalman filter, the reference model,
the sliding-mode position controller, and the landing controller that chains them with its phase
logic. The simulated world and the closed-loop simulation are in :mod:`uadlib.sim`; see
docs/landing.md.
"""

from uadlib.landing.box_centre import box_ground_centre, rotated_half_extent
from uadlib.landing.controller import LandingConfig, LandingController, LandingPhase
from uadlib.landing.kalman import KinematicKalmanFilter, LinearKalmanFilter
from uadlib.landing.pixel_metric import (
    DownwardCamera,
    attitude_matrix,
    compensate_range,
    corrected_height,
    paper_attitude_compensation,
    pixel_to_ground_offset,
    pixel_to_metric_level,
    pixel_to_sensor_mm,
    project_ground_point,
    sensor_to_metric,
)
from uadlib.landing.pixel_tables import attitude_compensation_table, attitude_sweep, fixed_attitude_table
from uadlib.landing.reference_model import ReferenceModel, double_integrator
from uadlib.landing.sliding_mode import SlidingModeController, smooth_sign

__all__ = [
    "DownwardCamera",
    "KinematicKalmanFilter",
    "LandingConfig",
    "LandingController",
    "LandingPhase",
    "LinearKalmanFilter",
    "ReferenceModel",
    "SlidingModeController",
    "attitude_compensation_table",
    "attitude_matrix",
    "attitude_sweep",
    "box_ground_centre",
    "compensate_range",
    "corrected_height",
    "double_integrator",
    "fixed_attitude_table",
    "paper_attitude_compensation",
    "pixel_to_ground_offset",
    "pixel_to_metric_level",
    "pixel_to_sensor_mm",
    "project_ground_point",
    "rotated_half_extent",
    "sensor_to_metric",
    "smooth_sign",
]
