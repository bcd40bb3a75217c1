"""Reduced precision as a measured choice: an exported detector's mAP50 at each precision, recorded in the file.

:func:`measure_precisions` evaluates the fp32 export (onnxruntime, or OpenVINO for an IR) on a
dataset split, then the same file in OpenVINO at ``bf16`` and the calibrated int8 export in
onnxruntime, each through the validator (:func:`uadlib.engine.evaluate.evaluate`, the runtime's
decoding and NMS: what a vehicle runs). One record per precision goes into the files' metadata
under ``precision_checks``: precision, backend, what the engine computed at, mAP50, the fp32 mAP50,
the split and its image count, the CPU and its flags, and whether it passed (mAP50 at most
:data:`~uadlib.runtime.backends.choice.MAX_MAP50_DROP` below fp32's).
:class:`uadlib.runtime.Detector` runs bf16 or int8 only with a passing record.

A bf16 record measured on a CPU without native bf16 does not pass: OpenVINO computes at fp32
there whatever the hint says, so the record measures fp32 (its ``compute`` says so).
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

from uadlib.engine.onnx_backend import OnnxDetector
from uadlib.runtime import Detector
from uadlib.runtime.backends import is_ir, openvino_installed
from uadlib.runtime.backends.choice import MAX_MAP50_DROP, record_passes
from uadlib.runtime.backends.cpu import cpu_info

PRECISION_KEY = "precision_checks"
MEASURED = ("bf16", "int8")


class _EngineModel(OnnxDetector):
    """A runtime :class:`Detector` (any backend and precision) behind the validator's model interface."""

    def __init__(self, detector: Detector):  # the Detector is built here, not from a path
        self.runtime = detector
        self.path = str(detector.path)
        self.names = list(detector.names)
        self.nc = detector.nc
        self.task = detector.task
        self.imgsz = detector.imgsz
        self.fixed_batch = detector.fixed_batch
        self.end2end = detector.end2end


def evaluate_map50(
    detector: Detector, data: str | os.PathLike | None, split: str, batch: int, workers: int
) -> tuple[float, int, str]:
    """(mAP50, images, the dataset YAML's name) of ``detector`` on ``split`` of ``data`` (default: the
    dataset the file records it was trained on)."""
    from uadlib.engine.data_setup import eval_dataset
    from uadlib.engine.evaluate import ValInputs, build_loader, evaluate
    from uadlib.engine.validator import check_class_count

    trained = detector.metadata.get("dataset") or {}
    d = eval_dataset(os.fspath(data) if data is not None else None, None, trained)
    label = str(d["yaml_file"])
    check_class_count(detector.nc, d["nc"], d["single_cls"], model_label=str(detector.path), data_label=label)
    inputs = ValInputs(_EngineModel(detector), str(detector.path), d, split, detector.imgsz[0])
    if not inputs.images:
        raise ValueError(f"{label}: split {split!r} is empty or missing")
    results = evaluate(inputs, build_loader(inputs, batch, workers), project=None, plots=False)
    return float(results.map50), len(inputs.images), Path(label).name


def _record(det: Detector, precision: str, map50: float, fp32: dict, compute: str) -> dict:
    rec: dict[str, Any] = {
        "precision": precision,
        "backend": det.backend,
        "compute": compute,
        "file": det.path.name,
        "map50": map50,
        "fp32_map50": fp32["map50"],
        "fp32_backend": fp32["backend"],
        "drop_points": round((fp32["map50"] - map50) * 100, 4),
        "max_drop_points": MAX_MAP50_DROP * 100,
        "split": fp32["split"],
        "data": fp32["data"],
        "images": fp32["images"],
        "cpu": cpu_info().describe(),
    }
    rec["passed"] = record_passes(rec)
    return rec


def measure_precisions(
    path: str | os.PathLike,
    data: str | os.PathLike | None = None,
    *,
    precisions: tuple[str, ...] = MEASURED,
    int8_path: str | os.PathLike | None = None,
    split: str = "val",
    batch: int = 8,
    workers: int = 0,
    threads: int | None = None,
    write: bool = True,
) -> list[dict]:
    """Measure mAP50 of the fp32 export ``path`` (.onnx or IR .xml) and of its reduced precisions on ``split``.

    ``precisions``: ``"bf16"`` (``path`` in OpenVINO, skipped with a warning where it is not
    installed) and ``"int8"`` (``int8_path``, default ``NAME-int8.onnx`` beside an ONNX ``path``).
    With ``write``, every record goes into the metadata of ``path`` and of the int8 file. Returns
    the records, fp32's first.
    """
    bad = [p for p in precisions if p not in MEASURED]
    if bad:
        raise ValueError(f"precisions must be among {', '.join(MEASURED)}, got {bad}")
    path = Path(path)
    stored = read_file_metadata(path).get("precision", "fp32")
    if stored != "fp32":
        raise ValueError(f"{path}: measure_precisions takes the fp32 export, not a {stored} file")
    ref = Detector(path, precision="fp32", threads=threads)
    map50, images, name = evaluate_map50(ref, data, split, batch, workers)
    fp32 = {"map50": map50, "backend": ref.backend, "split": split, "data": name, "images": images}
    records = [_record(ref, "fp32", map50, fp32, "fp32")]
    int8_file = None
    for precision in precisions:
        if precision == "bf16" and not openvino_installed():
            warnings.warn("bf16 not measured: it runs in OpenVINO (pip install 'uadlib[openvino]')", stacklevel=2)
            continue
        if precision == "bf16":
            det = Detector(path, backend="openvino", precision="bf16", threads=threads, require_record=False)
            compute = det.engine.precision  # fp32 on a CPU without native bf16
        else:
            int8_file = Path(int8_path) if int8_path is not None else path.with_name(f"{path.stem}-int8.onnx")
            det = Detector(int8_file, backend="onnxruntime", precision="int8", threads=threads, require_record=False)
            compute = "int8"
        records.append(_record(det, precision, evaluate_map50(det, data, split, batch, workers)[0], fp32, compute))
    if write:
        write_metadata(path, {PRECISION_KEY: records})
        if int8_file is not None:
            write_metadata(int8_file, {PRECISION_KEY: records})
    return records


def read_file_metadata(path: str | os.PathLike) -> dict:
    """The decoded uadlib metadata of an ONNX file or an OpenVINO IR."""
    if is_ir(path):
        from uadlib.export.openvino import read_ir_metadata

        return read_ir_metadata(path)
    from uadlib.export.onnx import read_metadata

    return read_metadata(path)


def write_metadata(path: str | os.PathLike, entries: dict) -> None:
    """Add or replace metadata entries (JSON values) of an ONNX file or an OpenVINO IR."""
    if is_ir(path):
        from uadlib.export.openvino import write_ir_metadata

        write_ir_metadata(path, entries)
        return
    import onnx

    proto = onnx.load(str(path))
    keep = [(e.key, e.value) for e in proto.metadata_props if e.key not in entries]
    del proto.metadata_props[:]
    for key, value in [*keep, *((k, json.dumps(v)) for k, v in entries.items())]:
        proto.metadata_props.add(key=key, value=value)
    from uadlib.export.onnx import save_model_file

    save_model_file(proto, path)  # atomic: a full disk keeps the file as it was


def summary(records: list[dict]) -> list[str]:
    """One line per record: ``bf16 openvino (computed fp32): mAP50 0.612 vs fp32 0.615: passed``."""
    lines = []
    for r in records:
        verdict = "reference" if r["precision"] == "fp32" else ("passed" if r["passed"] else "not vouched")
        lines.append(
            f"{r['precision']} {r['backend']} (computed {r['compute']}): mAP50 {r['map50']:.4f} vs fp32 "
            f"{r['fp32_map50']:.4f} on {r['data']} {r['split']} ({r['images']} images): {verdict}"
        )
    return lines
