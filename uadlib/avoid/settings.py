"""The settings of one ``uad-avoid`` deployment run, one YAML file: camera, detector, planner, SGBM, vehicle.

Sections (every key optional; see docs/avoid.md):

- ``camera``: the stereo sources and calibration, and how live frames are paired;
- ``detector``: the exported model and its thresholds;
- ``planner``: every :class:`uadlib.avoid.AvoidanceConfig` key (``kinds`` and ``class_kinds`` included);
- ``sgbm``: the :class:`uadlib.stereo.disparity.SGBMConfig` keys on top of :func:`default_sgbm`
  (``num_disparities: null`` reaches ``nearest_m``);
- ``vehicle``: the MAVLink link and the :class:`uadlib.vehicle.VehicleLimits` it never exceeds.

:func:`load_avoid_settings` reads a file (``uadlib.core.settings``: a bad key or value is one line
with the file and line). Deployment side: no torch.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field

from uadlib.avoid.config import AvoidanceConfig
from uadlib.avoid.pipeline import ranging_penalties
from uadlib.core.settings import SettingsError, dump_settings, read_settings, replace_section
from uadlib.runtime.backends import BACKENDS, PRECISIONS
from uadlib.stereo.calibration import StereoCalibration
from uadlib.stereo.disparity import SGBMConfig
from uadlib.vehicle.setpoints import VehicleLimits


@dataclass(frozen=True)
class CameraSettings:
    """The stereo input.

    Attributes:
        left, right: two images, videos or folders; or live sources (a camera index, a stream URL, a
            GStreamer pipeline): ``left`` alone is one side-by-side stream, both two sources paired by time.
        calib: stereo calibration file (uadlib.stereo.save_calibration).
        pair_tolerance_s: two live sources: frames within this many seconds make a pair.
        first_frame_timeout_s: a live source that delivers no frame in this time is an error.
    """

    left: str | None = None
    right: str | None = None
    calib: str | None = None
    pair_tolerance_s: float = 0.02
    first_frame_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        for name in ("pair_tolerance_s", "first_frame_timeout_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"camera.{name} must be finite and > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class DetectorSettings:
    """The exported detector: ``model`` path, thresholds, intra-op ``threads`` (None: the runtime's default,
    every core), the ``backend`` and ``precision`` :class:`uadlib.runtime.Detector` runs it with
    (docs/backends.md), and ``spinning`` (default False: onnxruntime's workers do not busy-wait after a
    run, so SGBM and the planner get the cores; docs/avoid.md)."""

    model: str | None = None
    conf: float = 0.25
    iou: float = 0.7
    threads: int | None = None
    backend: str = "auto"
    precision: str = "auto"
    spinning: bool = False

    def __post_init__(self) -> None:
        for name in ("conf", "iou"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"detector.{name} must be in [0, 1], got {getattr(self, name)}")
        for name, allowed in (("backend", ("auto", *BACKENDS)), ("precision", ("auto", *PRECISIONS))):
            if getattr(self, name) not in allowed:
                raise ValueError(f"detector.{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        if self.threads is not None and self.threads < 1:
            raise ValueError(f"detector.threads must be >= 1 or null, got {self.threads}")


@dataclass(frozen=True)
class SGBMSettings:
    """uad-avoid's depth stage: the :class:`SGBMConfig` keys with the values of
    :func:`uadlib.avoid.pipeline.default_sgbm`, matched on the grey images.

    ``num_disparities`` None takes the range that reaches ``nearest_m`` metres with the calibration;
    ``grey`` (default true) matches the grey images: a frame 1.17x faster than with colour on the main
    job's flight, and no goal rate of the flight study lower (docs/avoid.md); ``p1`` / ``p2`` None take
    8 and 32 per channel matched (8 / 32 grey, 24 / 96 colour: :func:`uadlib.avoid.pipeline.default_sgbm`'s).
    ``regions`` (default true) matches only where the planner reads depth
    (``AvoidancePipeline(depth="regions")``: the same commands at less SGBM time, docs/avoid.md); false
    matches the whole frame on every frame.
    """

    nearest_m: float = 1.0
    num_disparities: int | None = None
    min_disparity: int = 0
    block_size: int = 5
    p1: int | None = None
    p2: int | None = None
    disp12_max_diff: int = 1
    pre_filter_cap: int = 63
    uniqueness_ratio: int = 10
    speckle_window_size: int = 100
    speckle_range: int = 2
    mode: str = "sgbm_3way"
    min_texture: float = 0.5
    grey: bool = True
    regions: bool = True

    @property
    def depth(self) -> str:
        """The pipeline's ``depth`` mode these settings ask for."""
        return "regions" if self.regions else "full"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.nearest_m) and self.nearest_m > 0):
            raise ValueError(f"sgbm.nearest_m must be finite and > 0, got {self.nearest_m}")
        self.config(None)  # SGBMConfig checks the rest

    def config(self, calibration: StereoCalibration | None) -> SGBMConfig:
        """The SGBM settings for ``calibration`` (None: a placeholder range, for checking only)."""
        n = self.num_disparities
        if n is None:
            d_max = calibration.focal_px * calibration.baseline / self.nearest_m if calibration is not None else 63
            n = int(math.ceil((d_max + 1) / 16.0) * 16)
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(SGBMConfig)}
        p1, p2 = ranging_penalties(1 if self.grey else 3)
        p1, p2 = (p1 if self.p1 is None else self.p1), (p2 if self.p2 is None else self.p2)
        return SGBMConfig(**{**values, "num_disparities": n, "p1": p1, "p2": p2})


@dataclass(frozen=True)
class VehicleSettings:
    """The MAVLink link (uadlib.vehicle.MavlinkVehicle) and the limits of its setpoints.

    Attributes:
        mavlink: pymavlink connection string (``udpout:127.0.0.1:14540``, ``tcp:HOST:5762``,
            ``/dev/ttyACM0``); None sends nothing.
        frame: ``body_ned``, ``body_offset_ned`` or ``local_ned``.
        setpoint_hz, heartbeat_hz: streaming rates.
        perception_timeout_s: no command for this long -> a hover setpoint.
        link_timeout_s: no vehicle heartbeat for this long -> no setpoints.
        link_wait_s: before the first frame, wait this long for the vehicle's heartbeat (0: do not wait).
        limits: speeds and rates (the simulated drone's defaults).
    """

    mavlink: str | None = None
    frame: str = "body_ned"
    setpoint_hz: float = 10.0
    heartbeat_hz: float = 1.0
    perception_timeout_s: float = 0.5
    link_timeout_s: float = 3.0
    link_wait_s: float = 10.0
    limits: VehicleLimits = field(default_factory=VehicleLimits)

    def __post_init__(self) -> None:
        from uadlib.vehicle.setpoints import FRAMES

        if self.frame not in FRAMES:
            raise ValueError(f"vehicle.frame must be one of {sorted(FRAMES)}, got {self.frame!r}")
        for name in ("setpoint_hz", "perception_timeout_s", "link_timeout_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"vehicle.{name} must be finite and > 0, got {getattr(self, name)}")
        if not self.heartbeat_hz >= 1:
            raise ValueError(f"vehicle.heartbeat_hz must be >= 1, got {self.heartbeat_hz}")
        if not (math.isfinite(self.link_wait_s) and self.link_wait_s >= 0):
            raise ValueError(f"vehicle.link_wait_s must be finite and >= 0, got {self.link_wait_s}")

    def open(self, on_event=None):
        """The :class:`uadlib.vehicle.MavlinkVehicle` of these settings (``mavlink`` must be set)."""
        from uadlib.vehicle import MavlinkVehicle

        return MavlinkVehicle(
            str(self.mavlink),
            limits=self.limits,
            frame=self.frame,
            setpoint_hz=self.setpoint_hz,
            heartbeat_hz=self.heartbeat_hz,
            perception_timeout_s=self.perception_timeout_s,
            link_timeout_s=self.link_timeout_s,
            on_event=on_event,
        )


@dataclass(frozen=True)
class AvoidSettings:
    """Everything one ``uad-avoid`` run uses; ``--config FILE`` reads it, ``--print-config`` writes it."""

    camera: CameraSettings = field(default_factory=CameraSettings)
    detector: DetectorSettings = field(default_factory=DetectorSettings)
    planner: AvoidanceConfig = field(default_factory=AvoidanceConfig)
    sgbm: SGBMSettings = field(default_factory=SGBMSettings)
    vehicle: VehicleSettings = field(default_factory=VehicleSettings)


def load_avoid_settings(path: str | os.PathLike | None) -> AvoidSettings:
    """The settings in ``path`` (None: the defaults); :class:`SettingsError` names a bad key's file and line."""
    return AvoidSettings() if path is None else read_settings(AvoidSettings, path)


__all__ = [
    "AvoidSettings",
    "CameraSettings",
    "DetectorSettings",
    "SGBMSettings",
    "SettingsError",
    "VehicleSettings",
    "dump_settings",
    "load_avoid_settings",
    "replace_section",
]
