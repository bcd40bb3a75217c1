"""The settings of one ``uad-track`` run, one YAML file: input, tracker, SAP tracker, servo, vehicle.

Sections (every key optional; see docs/tracking.md):

- ``input``: the video, folder or live source (``video``) and the first-frame wait of a live one;
- ``tracker``: the method, the models and the detector's thresholds (:class:`TrackerSettings`);
- ``sap``: every :class:`uadlib.track.sap.SearchAreaConfig` key, the particle filter's included;
- ``servo``: every :class:`uadlib.track.servo.ServoConfig` key (``dt`` follows the source's frame rate);
- ``vehicle``: the MAVLink link and its limits (as for ``uad-avoid``).

:func:`load_track_settings` reads a file (``uadlib.core.settings``: a bad key or value is one line with
the file and line); :func:`track_options` turns the settings into :class:`uadlib.track.run.TrackOptions`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from uadlib.avoid.settings import VehicleSettings
from uadlib.core.settings import read_settings
from uadlib.runtime.backends import BACKENDS, PRECISIONS
from uadlib.track.run import METHODS, TrackOptions
from uadlib.track.sap import SearchAreaConfig
from uadlib.track.servo import ServoConfig


@dataclass(frozen=True)
class InputSettings:
    """``video``: a video, an image, a folder, a glob pattern or a live source; ``first_frame_timeout_s``:
    how long a live source may take to deliver its first frame; ``max_frames``: stop after this many."""

    video: str | None = None
    first_frame_timeout_s: float = 10.0
    max_frames: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.first_frame_timeout_s) and self.first_frame_timeout_s > 0):
            raise ValueError(f"input.first_frame_timeout_s must be finite and > 0, got {self.first_frame_timeout_s}")
        if self.max_frames is not None and self.max_frames < 1:
            raise ValueError(f"input.max_frames must be >= 1 or null, got {self.max_frames}")


@dataclass(frozen=True)
class TrackerSettings:
    """The tracker: ``method`` (sap, full, adnet), ``model``, the adnet ``detector`` or ``init_box``, the
    servo's ``reference_size`` (None: the first box's) and the detector's ``conf``, ``iou``, ``threads``,
    ``backend`` and ``precision`` (:class:`uadlib.runtime.Detector`'s; the action network runs in onnxruntime)."""

    method: str = "sap"
    model: str | None = None
    detector: str | None = None
    init_box: tuple[float, float, float, float] | None = None
    reference_size: float | None = None
    conf: float = 0.25
    iou: float = 0.7
    threads: int | None = None
    backend: str = "auto"
    precision: str = "auto"

    def __post_init__(self) -> None:
        for name, allowed in (("backend", ("auto", *BACKENDS)), ("precision", ("auto", *PRECISIONS))):
            if getattr(self, name) not in allowed:
                raise ValueError(f"tracker.{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        if self.method not in METHODS:
            raise ValueError(f"tracker.method must be one of {', '.join(METHODS)}, got {self.method!r}")
        for name in ("conf", "iou"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"tracker.{name} must be in [0, 1], got {getattr(self, name)}")
        box = self.init_box
        if box is not None and not (box[2] > box[0] and box[3] > box[1]):
            raise ValueError(f"tracker.init_box must be x1, y1, x2, y2 with x2 > x1 and y2 > y1, got {list(box)}")
        if self.reference_size is not None and not self.reference_size > 0:
            raise ValueError(f"tracker.reference_size must be > 0 or null, got {self.reference_size}")
        if self.threads is not None and self.threads < 1:
            raise ValueError(f"tracker.threads must be >= 1 or null, got {self.threads}")


@dataclass(frozen=True)
class TrackSettings:
    """Everything one ``uad-track`` run uses; ``--config FILE`` reads it, ``--print-config`` writes it."""

    input: InputSettings = field(default_factory=InputSettings)
    tracker: TrackerSettings = field(default_factory=TrackerSettings)
    sap: SearchAreaConfig = field(default_factory=SearchAreaConfig)
    servo: ServoConfig = field(default_factory=ServoConfig)
    vehicle: VehicleSettings = field(default_factory=VehicleSettings)


def load_track_settings(path: str | os.PathLike | None) -> TrackSettings:
    """The settings in ``path`` (None: the defaults); :class:`SettingsError` names a bad key's file and line."""
    return TrackSettings() if path is None else read_settings(TrackSettings, path)


def track_options(settings: TrackSettings, video: bool = True, draw: bool = True) -> TrackOptions:
    """The :class:`TrackOptions` of ``settings`` (``video``/``draw``: how annotated frames are written)."""
    t, sap = settings.tracker, settings.sap
    return TrackOptions(
        model=str(t.model),
        method=t.method,
        detector=t.detector,
        init_box=t.init_box,
        reference_size=t.reference_size,
        conf=t.conf,
        iou=t.iou,
        threads=t.threads,
        backend=t.backend,
        precision=t.precision,
        margin=sap.margin,
        min_crop=sap.min_crop,
        lost_after=sap.lost_after,
        video=video,
        draw=draw,
        sap=sap,
        servo=settings.servo,
        max_frames=settings.input.max_frames,
        first_frame_timeout_s=settings.input.first_frame_timeout_s,
    )
