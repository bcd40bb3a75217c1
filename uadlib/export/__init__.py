"""torch -> ONNX export and its verification (docs/export.md)."""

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

__all__ = [
    "ExportError",
    "ExportReport",
    "VerificationError",
    "detector_metadata",
    "export_detector",
    "export_detector_report",
    "export_onnx",
    "load_detector",
    "read_metadata",
    "verify_detector",
    "verify_onnx",
]
