"""A verified ONNX export -> OpenVINO IR (``model.xml`` + ``model.bin``), the same metadata, verified again.

:func:`export_openvino` converts the file with ``openvino.convert_model`` and writes it with
``openvino.save_model`` (``compress_to_fp16=False``: the weights stay as exported). The ONNX file's
metadata (class names, task, input size, strides, its verification ...) goes into the IR's
``rt_info`` under ``uadlib``, one JSON string per key, as in the ONNX ``metadata_props``; the
runtime reads it there (:mod:`uadlib.runtime.backends.openvino`). The IR is then run in OpenVINO
on the probe batch of the ONNX verification (uniform noise, seed ``PROBE_SEED``) and compared
with onnxruntime running the ONNX file: fp32 and fp16 within :data:`IR_TOLERANCE` relative per
output group (:func:`uadlib.export.verify.relative_errors`), int8 by correlation. The record goes
into the IR's metadata as ``openvino``. Needs the extra ``uadlib[openvino]``.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from uadlib.export.verify import (
    INT8_MIN_CORRELATION,
    VerificationError,
    correlations,
    ort_session,
    relative_errors,
    run_onnx,
)
from uadlib.runtime.backends.openvino import core

IR_TOLERANCE = {"fp32": 1e-4, "fp16": 1e-4}  # the IR against onnxruntime running the same file
PROBE_SEED = 0  # the seed of export_detector's probe batch
METADATA_SECTION = "uadlib"


class OpenVinoMissing(ImportError):
    """The IR needs OpenVINO: ``pip install 'uadlib[openvino]'``."""


def _openvino():
    try:
        import openvino  # type: ignore[import-untyped,import-not-found,unused-ignore]
    except ImportError:
        raise OpenVinoMissing("OpenVINO IR export needs openvino: pip install 'uadlib[openvino]'") from None
    return openvino


def ir_path(onnx_path: str | os.PathLike) -> Path:
    """``best.xml`` beside ``best.onnx`` (its weights in ``best.bin``)."""
    return Path(onnx_path).with_suffix(".xml")


def probe_batch(meta: dict) -> np.ndarray:
    """The probe batch of the ONNX verification, rebuilt from the metadata (a dynamic file: batch 2)."""
    import torch

    h, w = meta["imgsz"]
    batch = meta.get("batch") or 2
    gen = torch.Generator().manual_seed(PROBE_SEED)
    return torch.rand(batch, 3, h, w, generator=gen).numpy()


def read_ir_metadata(path: str | os.PathLike) -> dict:
    """The decoded ``uadlib`` metadata of an IR (JSON values; strings kept as they are)."""
    from uadlib.runtime.backends.openvino import read_model, rt_metadata
    from uadlib.runtime.metadata import parse_metadata

    return parse_metadata(rt_metadata(read_model(Path(path))))


def _set_entries(model, entries: dict) -> None:
    for key, value in entries.items():
        model.set_rt_info(json.dumps(value), [METADATA_SECTION, key])


def write_ir_metadata(path: str | os.PathLike, entries: dict) -> None:
    """Add or replace metadata entries of an IR (``.xml`` and ``.bin`` rewritten side by side)."""
    ov = _openvino()
    path = Path(path)
    model = core().read_model(str(path))
    _set_entries(model, entries)
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=".uadlib-ir-") as tmp:
        staged = Path(tmp) / path.name
        ov.save_model(model, str(staged), compress_to_fp16=False)
        del model  # the weights of the old .bin may be mapped until the model goes
        os.replace(staged.with_suffix(".bin"), path.with_suffix(".bin"))
        os.replace(staged, path)


def _pair_end2end(got: np.ndarray, want: np.ndarray) -> tuple[np.ndarray, int]:
    """End-to-end rows paired (:func:`~uadlib.export.verify.match_end2end_rows`); the rows whose score ties the
    lowest kept score are compared by score only, since the engines may keep different members of that tie
    (an untrained model's scores tie by the hundred). Returns the paired rows and how many were score-only."""
    from uadlib.export.verify import match_end2end_rows

    got = match_end2end_rows(got, want).copy()
    lowest = want[..., 4].min(axis=1, keepdims=True)
    boundary = np.abs(want[..., 4] - lowest) <= 1e-6 * np.maximum(np.abs(lowest), 1.0)
    got[boundary, :4], got[boundary, 5] = want[boundary, :4], want[boundary, 5]
    return got, int(boundary.sum())


def compare_ir(xml: Path, onnx_path: Path, meta: dict) -> dict:
    """Run the IR in OpenVINO and the ONNX file in onnxruntime on the probe batch; the verification record.

    Raises :class:`VerificationError` when they differ beyond the bound of the file's precision.
    """
    from uadlib.runtime.backends.openvino import OpenVinoBackend

    images = probe_batch(meta)
    want = run_onnx(ort_session(onnx_path), images)
    engine = OpenVinoBackend(xml)
    fixed = engine.inputs[0].shape[0]
    step = fixed if isinstance(fixed, int) else images.shape[0]
    got = np.concatenate([engine.run(images[i : i + step]) for i in range(0, images.shape[0], step)], 0)
    nc, end2end, precision = int(meta["nc"]), bool(meta.get("end2end")), str(meta.get("precision", "fp32"))
    tied = 0
    if end2end:
        got, tied = _pair_end2end(got, want)
    rel = relative_errors(got, want, nc, end2end)
    record: dict = {
        "against": "onnxruntime running the ONNX file",
        "precision": precision,
        "images": int(images.shape[0]),
        "probe": f"uniform noise in [0, 1], seed {PROBE_SEED}, batch {images.shape[0]}",
        "relative_error": rel,
        "openvino": str(_openvino().__version__),
    }
    if end2end:
        record["boundary_rows_scores_only"] = tied
    if precision == "int8":
        corr = correlations(got, want, nc, end2end)
        record.update(correlation=corr, min_correlation=INT8_MIN_CORRELATION)
        if not all(v >= INT8_MIN_CORRELATION for v in corr.values()):
            raise VerificationError(f"{xml}: the int8 IR correlates poorly with onnxruntime ({corr})")
        return record
    bound = IR_TOLERANCE.get(precision, 1e-4)
    record["tolerance"] = bound
    if not all(v <= bound for v in rel.values()):
        worst = ", ".join(f"{k} {v:.3g}" for k, v in rel.items())
        raise VerificationError(
            f"{xml}: OpenVINO output differs from onnxruntime: relative error {worst} (> {bound:g})"
        )
    return record


def export_openvino(onnx_path: str | os.PathLike, out: str | os.PathLike | None = None) -> tuple[Path, dict]:
    """Convert a uadlib ONNX export to a verified IR; returns (the ``.xml`` path, the verification record).

    ``out``: the ``.xml`` to write (default: beside the ONNX file). The IR is written, verified and given
    its record in a temporary folder beside ``out``, and only then renamed into place (``.bin`` first):
    a failure (a full disk, a failed verification) leaves the previous ``.xml`` and ``.bin`` as they
    were. Raises :class:`OpenVinoMissing` without OpenVINO, ValueError for a file without uadlib
    metadata or an ``out`` that is not ``NAME.xml``, :class:`VerificationError` when the IR does not
    reproduce onnxruntime, :class:`uadlib.core.files.OutputPathError` when the IR cannot be written there.
    """
    from uadlib.core.files import check_output_folder
    from uadlib.export.onnx import read_metadata

    ov = _openvino()
    onnx_path = Path(onnx_path)
    xml = Path(out) if out is not None else ir_path(onnx_path)
    if xml.suffix.lower() != ".xml":
        raise ValueError(f"{xml}: an OpenVINO IR is written as NAME.xml (+ NAME.bin)")
    in_the_way = [p for p in (xml, xml.with_suffix(".bin")) if p.is_dir()]
    if in_the_way:
        raise ValueError(f"{in_the_way[0]} is a folder; the IR needs that name for its file")
    meta = read_metadata(onnx_path)
    if "imgsz" not in meta or "nc" not in meta:
        raise ValueError(f"{onnx_path}: no uadlib detector metadata; export it with uad-export first")
    check_output_folder(xml.parent, "the IR's folder")
    xml.parent.mkdir(parents=True, exist_ok=True)
    try:
        model = ov.convert_model(str(onnx_path))
    except Exception as e:  # the frontend raises its own types for operators it has no rule for
        raise VerificationError(f"{onnx_path}: OpenVINO {ov.__version__} cannot convert it ({_first(e)})") from None
    _set_entries(model, meta)
    with tempfile.TemporaryDirectory(dir=xml.parent, prefix=f".{xml.stem}.ir-", suffix=".tmp") as tmp:
        staged = Path(tmp) / xml.name
        _save(ov, model, staged, xml)
        del model
        try:
            record = compare_ir(staged, onnx_path, meta)
        except VerificationError as e:
            raise VerificationError(str(e).replace(str(staged), str(xml))) from None
        write_ir_metadata(staged, {"openvino": record})
        os.replace(staged.with_suffix(".bin"), xml.with_suffix(".bin"))
        os.replace(staged, xml)
    return xml, record


def _first(error: BaseException) -> str:
    return (str(error).strip().splitlines() or [type(error).__name__])[0][:200]


def _save(ov, model, staged: Path, xml: Path) -> None:
    """``openvino.save_model`` into the staging folder; a failure (OpenVINO's own error types, a full disk
    among the causes) is an :class:`~uadlib.core.files.OutputPathError` naming the IR."""
    from uadlib.core.files import OutputPathError

    try:
        ov.save_model(model, str(staged), compress_to_fp16=False)
    except Exception as e:
        raise OutputPathError(f"{xml}: OpenVINO could not write the IR ({_first(e)})") from None
