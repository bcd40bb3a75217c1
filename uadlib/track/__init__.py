"""Drone pursuit (paper 001): search-area-proposal tracking, visual servoing, the action-decision tracker.

Deployment side: numpy, OpenCV and onnxruntime only (never torch). See ``docs/tracking.md``.

Names are imported on first use, so that a module of this package (``uadlib.track.actions``, the
action set that the training side reads too) loads without the others.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names below, for type checkers; at run time __getattr__ imports them
    from uadlib.track.adnet import ActionTracker, ActionTrackerConfig
    from uadlib.track.draw import draw_particles
    from uadlib.track.particles import ParticleConfig, ParticleFilter, effective_sample_size, systematic_resample
    from uadlib.track.regions import crop_to_frame, detect_in_region, frame_to_crop, proposal_region
    from uadlib.track.run import TrackOptions, TrackRun, track_video
    from uadlib.track.sap import FullFrameTracker, SearchAreaConfig, SearchAreaTracker
    from uadlib.track.servo import SERVO_ACTIONS, Command, ServoConfig, VisualServo, box_size, visual_servo_command
    from uadlib.track.state import Tracker, TrackState

_LAZY = {
    "ActionTracker": "adnet",
    "ActionTrackerConfig": "adnet",
    "Command": "servo",
    "FullFrameTracker": "sap",
    "ParticleConfig": "particles",
    "ParticleFilter": "particles",
    "SERVO_ACTIONS": "servo",
    "SearchAreaConfig": "sap",
    "SearchAreaTracker": "sap",
    "ServoConfig": "servo",
    "TrackOptions": "run",
    "TrackRun": "run",
    "TrackState": "state",
    "Tracker": "state",
    "VisualServo": "servo",
    "box_size": "servo",
    "crop_to_frame": "regions",
    "detect_in_region": "regions",
    "draw_particles": "draw",
    "effective_sample_size": "particles",
    "frame_to_crop": "regions",
    "proposal_region": "regions",
    "systematic_resample": "particles",
    "track_video": "run",
    "visual_servo_command": "servo",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"uadlib.track.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'uadlib.track' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "ActionTracker",
    "ActionTrackerConfig",
    "Command",
    "FullFrameTracker",
    "ParticleConfig",
    "ParticleFilter",
    "SERVO_ACTIONS",
    "SearchAreaConfig",
    "SearchAreaTracker",
    "ServoConfig",
    "TrackOptions",
    "TrackRun",
    "TrackState",
    "Tracker",
    "VisualServo",
    "box_size",
    "crop_to_frame",
    "detect_in_region",
    "draw_particles",
    "effective_sample_size",
    "frame_to_crop",
    "proposal_region",
    "systematic_resample",
    "track_video",
    "visual_servo_command",
]
