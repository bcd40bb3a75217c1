"""``export_detector``: a detector (model, checkpoint or zoo config) -> a verified ONNX file.

Steps: resolve the model; copy it, switch it to eval and fuse BatchNorm; check and round the input
size to the model's largest stride; pick the opset and the deformable conv's ONNX form; swap in
the export-friendly substitutes (:mod:`uadlib.export.friendly`); trace it with standard ONNX
operators only (fp32, or the fp16 graph of :class:`HalfDetector`); embed the
metadata; ``onnx.checker.check_model``; run the file in onnxruntime on a probe batch and compare
with the fp32 PyTorch model (:mod:`uadlib.export.verify`); for int8, quantize the verified fp32
file (:mod:`uadlib.export.quantize`) and check it on calibration images.  See docs/export.md.
"""

from __future__ import annotations

import copy
import os
import tempfile
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from uadlib.core.files import check_output_folder
from uadlib.core.letterbox import round_to_stride
from uadlib.core.provenance import portable, provenance, run_folder_of
from uadlib.core.resources import shipped_path
from uadlib.engine.data_setup import trained_on
from uadlib.export.friendly import export_friendly
from uadlib.export.onnx import detector_metadata, export_onnx, save_model_file, staged
from uadlib.export.quantize import HalfDetector
from uadlib.export.verify import VerificationError, compare, file_size_mb
from uadlib.models.checkpoint import read_checkpoint
from uadlib.nn.dcn import ONNX_OPS, deform_convs, onnx_export_op
from uadlib.ops.end2end import END2END_LAYOUT, is_end2end

if TYPE_CHECKING:
    from uadlib.models.detection import DetectionModel

# Default opsets: 17 for plain models, 19 for models with deformable convs (the DeformConv
# operator; measured faster than the GridSample graph in onnxruntime, docs/export.md).
PLAIN_OPSET = 17
DEFORM_OPSET = ONNX_OPS["DeformConv"]
PRECISIONS = ("fp32", "fp16", "int8")
PROBE_SEED = 0


class ExportError(ValueError):
    """A request that cannot be exported (bad weights, size, opset, calibration data ...)."""


@dataclass
class ExportReport:
    """What :func:`export_detector_report` did: the file, its metadata and its verification."""

    path: Path
    metadata: dict
    verification: dict
    size_mb: float
    warnings: list[str] = field(default_factory=list)


def load_detector(source, nc: int | None = None) -> tuple[DetectionModel, str]:
    """(model, label) for a DetectionModel, a checkpoint path or a model config (zoo name or YAML).

    Raises :class:`ExportError` naming the file for a missing, corrupt or mismatched checkpoint or
    a config that does not build.
    """
    from uadlib.models import DetectionModel, build_model, load_model

    if isinstance(source, DetectionModel):
        return source, "model"
    if not isinstance(source, (str, os.PathLike)):
        raise ExportError(
            f"expected a DetectionModel, a checkpoint path or a model config, got {type(source).__name__}"
        )
    text = str(source)
    try:
        if text.endswith((".yaml", ".yml")):
            return build_model(text, nc=nc), text
        if nc is not None:
            raise ExportError("nc applies to a model config (.yaml), not to a checkpoint")
        return load_model(text), text
    except ExportError:
        raise
    except FileNotFoundError as e:
        raise ExportError(str(e).strip("'\"")) from None
    except (ValueError, KeyError) as e:  # ConfigError, unreadable checkpoint, StateDictMismatch
        raise ExportError(str(e).strip("'\"")) from None


def _checkpoint_of(source) -> tuple[dict, Path | None]:
    """(the checkpoint dict, the folder its paths are made relative to) of a checkpoint path: its trainer
    run folder (``RUN/weights/best.pt`` -> ``RUN``), else its own folder; ({}, None) for a model or a config."""
    if not isinstance(source, (str, os.PathLike)) or str(source).endswith((".yaml", ".yml")):
        return {}, None
    path = shipped_path("weights", source) or Path(source)
    return read_checkpoint(path), run_folder_of(path)


def _trained_on(ckpt: dict, run: Path | None) -> dict:
    """The dataset record of the checkpoint being exported, its paths made portable (a shipped YAML by
    name, another relative to ``run``: the run folder, or the checkpoint's folder); {} for a model or a config."""
    return portable(trained_on(ckpt), run) if ckpt else {}


def export_provenance(ckpt: dict | None = None, run: Path | None = None) -> dict:
    """The metadata's ``provenance``: the uadlib, torch and onnx versions and the git commit of this export,
    and under ``checkpoint`` the record the exported checkpoint carries (when it has one), its paths
    made portable."""
    import onnx

    record = provenance()
    record["onnx"] = str(onnx.__version__)
    recorded = (ckpt or {}).get("provenance")
    if isinstance(recorded, dict) and recorded:
        record["checkpoint"] = portable(recorded, run)
    return record


def _recorded_metrics(ckpt: dict) -> dict:
    """The validation metrics a training checkpoint records for its weights (epoch, mAP50, ...); {} otherwise."""
    metrics = ckpt.get("metrics")
    if not isinstance(metrics, dict) or not metrics:
        return {}
    out = {str(k): float(v) for k, v in metrics.items() if isinstance(v, (int, float))}
    if isinstance(ckpt.get("epoch"), int):
        out["epoch"] = ckpt["epoch"] + 1
    return out


def check_imgsz(imgsz, stride: int) -> tuple[tuple[int, int], str | None]:
    """(h, w) from an int or an (h, w) pair, each rounded up to a multiple of ``stride``; and the
    warning to give when rounding changed it."""
    size = [imgsz] if isinstance(imgsz, (int, np.integer)) else list(imgsz)
    if len(size) == 1:
        size = size * 2
    if len(size) != 2 or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v > 0 for v in size):
        raise ExportError(f"imgsz must be a positive int or a pair (h, w) of positive ints, got {imgsz!r}")
    rounded = tuple(round_to_stride(int(v), stride)[0] for v in size)
    note = None
    if rounded != tuple(int(v) for v in size):
        note = (
            f"imgsz {size[0]}x{size[1]} is not a multiple of the model's max stride {stride}; "
            f"using {rounded[0]}x{rounded[1]}"
        )
    return rounded, note  # type: ignore[return-value]


def choose_opset(model: nn.Module, opset: int | None, deform_op: str | None) -> tuple[int, str | None]:
    """(opset, deformable conv ONNX form or None without deformable convs); raises for an impossible pair."""
    has_dcn = bool(deform_convs(model))
    if deform_op is not None and deform_op not in ONNX_OPS:
        raise ExportError(f"deform_op must be one of {', '.join(ONNX_OPS)}, got {deform_op!r}")
    if opset is None:
        opset = ONNX_OPS[deform_op] if (has_dcn and deform_op) else (DEFORM_OPSET if has_dcn else PLAIN_OPSET)
        opset = max(opset, PLAIN_OPSET)
    low, high = 11, getattr(getattr(torch.onnx, "_constants", None), "ONNX_TORCHSCRIPT_EXPORTER_MAX_OPSET", 20)
    if not isinstance(opset, int) or not low <= opset <= high:
        raise ExportError(f"opset {opset} is not supported by the exporter (use {low}-{high})")
    if not has_dcn:
        return opset, None
    op = deform_op or ("DeformConv" if opset >= ONNX_OPS["DeformConv"] else "GridSample")
    if opset < ONNX_OPS[op]:
        raise ExportError(
            f"opset {opset} is too low for this model: its deformable convs export as {op}, "
            f"which needs opset >= {ONNX_OPS[op]}"
        )
    return opset, op


def default_path(source, label: str, precision: str) -> Path:
    """``best.onnx`` beside ``best.pt``; ``./NAME.onnx`` for a config; ``-fp16``/``-int8`` appended."""
    suffix = "" if precision == "fp32" else f"-{precision}"
    text = str(source) if isinstance(source, (str, os.PathLike)) else ""
    if text and not text.endswith((".yaml", ".yml")):
        p = Path(text)
        return p.with_name(f"{p.stem}{suffix}.onnx")
    stem = Path(label).stem if label.endswith((".yaml", ".yml")) else "model"
    return Path(f"{stem}{suffix}.onnx")


def _output_description(model: nn.Module) -> dict:
    """The metadata's description of the output: the canonical layout, or the end-to-end one (no NMS)."""
    if is_end2end(model):
        return {"name": "output", "layout": END2END_LAYOUT, "boxes": "xyxy input pixels", "scores": "class probability"}
    return {
        "name": "output",
        "layout": "(B, 4 + nc [+ 1], A)",
        "boxes": "xywh input pixels" if getattr(model, "task", "detect") == "detect" else "xywhr",
        "scores": "class probability",
    }


def _probe(batch: int, imgsz: tuple[int, int]) -> torch.Tensor:
    gen = torch.Generator().manual_seed(PROBE_SEED)
    return torch.rand(batch, 3, *imgsz, generator=gen)


def export_detector(
    model_or_weights,
    path: str | os.PathLike | None = None,
    imgsz=640,
    opset: int | None = None,
    dynamic: bool = False,
    half: bool = False,
    batch: int = 1,
    int8: bool = False,
    calib: str | os.PathLike | None = None,
    calib_images: int = 64,
    nc: int | None = None,
    deform_op: str | None = None,
    tolerance: float | None = None,
) -> Path:
    """Export a detector to ONNX, check it and verify it in onnxruntime; return the file's path.

    Args:
        model_or_weights: a ``DetectionModel``, a uadlib checkpoint (``best.pt``) or a model config
            (zoo name such as ``"uad-yolov8-v4.yaml"`` or a YAML path; ``nc`` sets its class count).
        path: output file, or a folder for the default name; default ``best.onnx`` beside
            ``best.pt``, ``./NAME.onnx`` for a config (``-fp16``/``-int8`` appended for those).
        imgsz: input size, an int or (h, w); rounded up to the model's max stride with a warning.
        opset: ONNX opset; default 17, or 19 when the model has deformable convs.
        dynamic: symbolic batch axis (then ``batch`` is the probe batch of the verification).
        half: fp16 weights and activations (float32 input and output).
        batch: fixed batch size of the input.
        int8: static int8 (QDQ) quantization calibrated on ``calib_images`` images of ``calib``.
        deform_op: "DeformConv", "GridSample" or "GridSampleConv" for the deformable convs; default by the opset.
        tolerance: bound of the relative error of fp32/fp16 (default ``verify.TOLERANCE``).

    Raises:
        ExportError: a request that cannot be met (named in the message).
        VerificationError: the written file does not reproduce PyTorch within the bound.
    """
    return export_detector_report(
        model_or_weights, path, imgsz, opset, dynamic, half, batch, int8, calib, calib_images, nc, deform_op, tolerance
    ).path


def export_detector_report(
    model_or_weights,
    path=None,
    imgsz=640,
    opset=None,
    dynamic=False,
    half=False,
    batch=1,
    int8=False,
    calib=None,
    calib_images=64,
    nc=None,
    deform_op=None,
    tolerance=None,
) -> ExportReport:
    """:func:`export_detector` returning an :class:`ExportReport` (used by ``uad-export``)."""
    if half and int8:
        raise ExportError("choose one of half (fp16) and int8")
    if int8 and calib is None:
        raise ExportError("int8 needs calibration images: pass calib=DATA.yaml (--calib)")
    if not isinstance(batch, int) or batch < 1:
        raise ExportError(f"batch must be a positive int, got {batch!r}")
    precision = "int8" if int8 else "fp16" if half else "fp32"
    # where the file goes is checked before any work: a folder in its place, a read-only folder, a full disk
    named = str(model_or_weights) if isinstance(model_or_weights, (str, os.PathLike)) else "model"
    out = output_path(model_or_weights, path, named, precision)
    check_output_folder(out.parent, "the output file's folder")
    source, label = load_detector(model_or_weights, nc)
    model = copy.deepcopy(source).float().eval().fuse()
    notes: list[str] = []
    size, note = check_imgsz(imgsz, int(model.stride.max()))
    if note:
        warnings.warn(note, stacklevel=2)
        notes.append(note)
    opset, op = choose_opset(model, opset, deform_op)
    calib_set = _calibration(calib, size, calib_images) if int8 else None
    if calib_set is not None and len(calib_set) < batch:
        raise ExportError(f"calibration data: {len(calib_set)} images, fewer than the batch of {batch}")
    probe = _probe(max(batch, 2) if dynamic else batch, size)  # a dynamic file is checked at batch 2
    with torch.no_grad():
        reference = model(probe).numpy()
    meta = detector_metadata(
        model,
        size,
        precision=precision,
        batch=None if dynamic else batch,
        dynamic=bool(dynamic),
        opset=opset,
        deform_op=op,
        source=Path(label).name,
        input={
            "name": "images",
            "dtype": "float32",
            "layout": "NCHW",
            "channels": "RGB",
            "range": [0.0, 1.0],
            "letterbox": {"pad_value": 114, "center": True},
        },
        output=_output_description(model),
    )
    ckpt, run = _checkpoint_of(model_or_weights)
    trained = _trained_on(ckpt, run)
    if trained:  # uad-val X.onnx evaluates on what the checkpoint was trained on, as uad-val X.pt does
        meta["dataset"] = trained
    meta["provenance"] = export_provenance(ckpt, run)
    recorded = _recorded_metrics(ckpt)
    if recorded:  # what the trainer measured on the validation set for the exported weights
        meta["checkpoint_metrics"] = recorded
    friendly = copy.deepcopy(model)  # what is traced: export-friendly substitutes swapped in
    export_friendly(friendly)
    graph = HalfDetector(copy.deepcopy(friendly)) if half else friendly
    # written, checked and verified under a temporary name beside ``out``, renamed over it only when all
    # of that passed: a full disk or a failed verification leaves the previous file as it was
    with staged(out) as tmp, _naming(tmp, out):
        if int8:
            verification = _export_int8(
                model, friendly, probe, tmp, opset, op, dynamic, batch, meta, reference, calib_set, tolerance
            )
        else:
            _trace(graph, probe, tmp, opset, op, dynamic, meta)
            verification = compare(tmp, reference, probe.numpy(), model.nc, precision, tolerance, is_end2end(model))
        verification["probe"] = f"uniform noise in [0, 1], seed {PROBE_SEED}, batch {probe.shape[0]}"
        meta["verification"] = verification
        _write_metadata(tmp, {"verification": verification})
    return ExportReport(out, meta, verification, file_size_mb(out), notes)


def output_path(model_or_weights, path: str | os.PathLike | None, label: str, precision: str) -> Path:
    """The file an export writes: ``path``, the default name inside ``path`` when it is a folder, or the
    default (:func:`default_path`); raises :class:`ExportError` when that file's place is a folder."""
    out = default_path(model_or_weights, label, precision)
    if path is not None:  # a folder gets the default file name
        out = Path(path) / out.name if Path(path).is_dir() else Path(path)
    if out.is_dir():
        raise ExportError(f"output file {out} is a folder; give the file to write (NAME.onnx)")
    return out


@contextmanager
def _naming(tmp: Path, out: Path) -> Iterator[None]:
    """Errors raised about the temporary file name the file they are about: ``out``."""
    try:
        yield
    except (ExportError, VerificationError) as e:
        if str(tmp) not in str(e):
            raise
        raise type(e)(str(e).replace(str(tmp), str(out))) from None


def verify_detector(path: str | os.PathLike, model_or_weights, tolerance: float | None = None) -> dict:
    """Re-run the verification of an exported fp32/fp16 file against a model (or its weights).

    The probe batch is rebuilt from the file's metadata (input size, batch, precision); raises
    :class:`VerificationError` when the file no longer reproduces the model, for example because
    it was altered after export.  Returns the verification record.
    """
    from uadlib.export.onnx import read_metadata

    meta = read_metadata(path)
    missing = [k for k in ("imgsz", "precision") if k not in meta]
    if missing:
        raise VerificationError(f"{path}: no uadlib export metadata {missing}; export it with export_detector")
    if meta["precision"] == "int8":
        raise VerificationError(f"{path}: an int8 file is checked against calibration images at export time")
    model = copy.deepcopy(load_detector(model_or_weights)[0]).float().eval().fuse()
    batch = meta.get("batch") or 2
    probe = _probe(batch, tuple(meta["imgsz"]))
    with torch.no_grad():
        reference = model(probe).numpy()
    return compare(path, reference, probe.numpy(), model.nc, meta["precision"], tolerance, is_end2end(model))


def _calibration(calib, size: tuple[int, int], n: int) -> np.ndarray:
    from uadlib.data.dataset_yaml import DatasetYAMLError
    from uadlib.export.quantize import calibration_images

    if not isinstance(n, int) or n < 1:
        raise ExportError(f"calib_images must be a positive int, got {n!r}")
    try:
        return calibration_images(calib, size, n)
    except (DatasetYAMLError, FileNotFoundError) as e:
        raise ExportError(f"calibration data: {e}") from None


def _trace(
    graph: nn.Module, probe: torch.Tensor, out: Path, opset: int, op: str | None, dynamic: bool, meta: dict
) -> None:
    """torch.onnx (TorchScript exporter) -> ``out``, then the checker; errors name the problem."""
    import onnx

    try:
        with onnx_export_op(graph, op or "GridSample"):
            export_onnx(graph, probe, out, opset=opset, dynamic_batch=dynamic, metadata=meta)
    except (RuntimeError, torch.onnx.errors.OnnxExporterError) as e:  # unsupported op at this opset ...
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ExportError(f"torch.onnx export failed at opset {opset}: {first}") from None
    try:
        onnx.checker.check_model(str(out), full_check=True)
    except onnx.checker.ValidationError as e:
        raise VerificationError(f"{out}: onnx.checker rejects the graph: {str(e).splitlines()[0]}") from None
    unknown = {n.domain for n in onnx.load(str(out), load_external_data=False).graph.node} - {"", "ai.onnx"}
    if unknown:
        raise VerificationError(f"{out}: non-standard operator domains {sorted(unknown)}")


def _export_int8(model, friendly, probe, out, opset, op, dynamic, batch, meta, reference, calib_set, tolerance) -> dict:
    """fp32 export (of ``friendly``) + verification in a temporary folder, then QDQ quantization
    into ``out`` and its check against ``model`` on the calibration images."""
    from uadlib.export.quantize import quantize_int8

    with tempfile.TemporaryDirectory(prefix="uadlib-export-") as tmp:
        fp32 = Path(tmp) / "fp32.onnx"
        _trace(friendly, probe, fp32, opset, op, dynamic, {**meta, "precision": "fp32"})
        fp32_check = compare(fp32, reference, probe.numpy(), model.nc, "fp32", tolerance, is_end2end(model))
        out.parent.mkdir(parents=True, exist_ok=True)
        with onnx_export_op(friendly, op or "GridSample"):
            method = quantize_int8(fp32, out, calib_set, batch, friendly, probe)
    _write_metadata(out, meta)
    images = calib_set[: max(1, min(len(calib_set), 8) // batch) * batch]
    with torch.no_grad():
        want = torch.cat([model(torch.from_numpy(images[i : i + batch])) for i in range(0, len(images), batch)]).numpy()
    record = compare(out, want, images, model.nc, "int8", end2end=is_end2end(model))
    record["fp32_before_quantization"] = fp32_check
    record["calibration"] = {
        "images": int(len(calib_set)),
        "method": method,
        "format": "QDQ",
        "weights": "int8 per-channel symmetric",
        "activations": "uint8 per-tensor",
    }
    return record


def _write_metadata(path: Path, entries: dict) -> None:
    """Add or replace metadata_props entries (JSON) of an ONNX file."""
    import json

    import onnx

    proto = onnx.load(str(path))
    keep = [e for e in proto.metadata_props if e.key not in entries]
    del proto.metadata_props[:]
    for e in keep:
        proto.metadata_props.add(key=e.key, value=e.value)
    for key, value in entries.items():
        proto.metadata_props.add(key=key, value=json.dumps(value))
    save_model_file(proto, path)


__all__ = [
    "ExportError",
    "ExportReport",
    "PRECISIONS",
    "VerificationError",
    "export_detector",
    "export_detector_report",
    "load_detector",
    "verify_detector",
]
