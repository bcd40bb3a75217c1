"""torch -> ONNX export and its verification (docs/export.md): detectors, and the action-decision network.

The action network's exporter (:mod:`uadlib.export.action`) is imported on first use: it reads the
format tag and action set from the tracker (``uadlib.track``), which the detector export does not need.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from uadlib.export.detector import (
    ExportError,
    ExportReport,
    export_detector,
    export_detector_report,
    load_detector,
    verify_detector,
)
from uadlib.export.onnx import detector_metadata, export_onnx, read_metadata, verify_onnx
from uadlib.export.verify import VerificationError

if TYPE_CHECKING:
    from uadlib.export.action import action_net_metadata, export_action_net

_ACTION = ("action_net_metadata", "export_action_net")


def __getattr__(name: str):
    if name in _ACTION:
        return getattr(importlib.import_module("uadlib.export.action"), name)
    raise AttributeError(f"module 'uadlib.export' has no attribute {name!r}")


__all__ = [
    "ExportError",
    "ExportReport",
    "VerificationError",
    "action_net_metadata",
    "detector_metadata",
    "export_detector",
    "export_detector_report",
    "export_action_net",
    "export_onnx",
    "load_detector",
    "read_metadata",
    "verify_detector",
    "verify_onnx",
]
