"""Which engine and precision a Detector runs: the asked ones, checked, or the fastest one vouched for.

Reduced precision is a measured choice, never a silent one: ``bf16`` (OpenVINO's
``INFERENCE_PRECISION_HINT``) and ``int8`` (the calibrated int8 export) run only when the file's
metadata holds a passing ``precision_checks`` record: that precision's mAP50 on the model's
validation split within :data:`MAX_MAP50_DROP` of fp32 (written by
:func:`uadlib.export.precision.measure_precisions`). ``"auto"`` takes bf16 in OpenVINO where the CPU
does bf16 in hardware and such a record exists, else fp32 (onnxruntime for ONNX files: at fp32
the two engines are level, docs/backends.md); :attr:`Choice.reason` says why in one line.
"""

from __future__ import annotations

from dataclasses import dataclass

from uadlib.runtime.backends import BACKENDS, OPENVINO_EXTRA, PRECISIONS
from uadlib.runtime.backends.cpu import CpuInfo
from uadlib.runtime.errors import RuntimeInputError

MAX_MAP50_DROP = 0.005  # 0.5 mAP50 points (mAP50 as a fraction of 1)
MEASURE_HINT = "measure it with uadlib.export.precision.measure_precisions"


@dataclass(frozen=True)
class Choice:
    """``backend`` and ``precision`` to run (``hint``: the compute precision asked of the engine), and why."""

    backend: str
    precision: str
    hint: str
    reason: str


def record_passes(record: dict) -> bool:
    """A record vouches for its precision when its engine computed at that precision and mAP50 fell at most
    :data:`MAX_MAP50_DROP` below fp32's, with an fp32 mAP50 above 0 (a model that detects something)."""
    try:
        fp32, got = float(record["fp32_map50"]), float(record["map50"])
    except (KeyError, TypeError, ValueError):
        return False
    computed = record.get("compute", record.get("precision"))
    return computed == record.get("precision") and fp32 > 0 and fp32 - got <= MAX_MAP50_DROP


def passing_record(records, precision: str, backend: str) -> dict | None:
    """The first record of ``records`` (the metadata's ``precision_checks``) that vouches for the pair."""
    for rec in records if isinstance(records, list) else []:
        if isinstance(rec, dict) and rec.get("precision") == precision and rec.get("backend") == backend:
            if record_passes(rec):
                return rec
    return None


def _vouched(rec: dict) -> str:
    return (
        f"mAP50 {float(rec['map50']):.3f} vs fp32 {float(rec['fp32_map50']):.3f} on {rec.get('split', '?')} "
        f"({rec.get('images', '?')} images)"
    )


def _engine(backend: str, ir: bool) -> str:
    return backend if backend != "auto" else ("openvino" if ir else "onnxruntime")


def check_names(backend: str, precision: str) -> None:
    if backend not in ("auto", *BACKENDS):
        raise RuntimeInputError(f"backend must be one of auto, {', '.join(BACKENDS)}, got {backend!r}")
    if precision not in ("auto", *PRECISIONS):
        raise RuntimeInputError(f"precision must be one of auto, {', '.join(PRECISIONS)}, got {precision!r}")


def choose(
    backend: str,
    precision: str,
    *,
    stored: str,
    records,
    ir: bool,
    cpu: CpuInfo,
    openvino: bool,
    where: str = "the file",
    vouch: bool = True,
) -> Choice:
    """The :class:`Choice` for a file stored at ``stored`` ("fp32", "fp16" or "int8") with ``records``.

    ``vouch=False`` runs an explicitly asked bf16 or int8 without a passing record (to measure it).
    """
    check_names(backend, precision)
    if ir and backend == "onnxruntime":
        raise RuntimeInputError(f"{where}: an OpenVINO IR file runs in OpenVINO only (backend='openvino')")
    if backend == "openvino" and not openvino:
        raise RuntimeInputError(OPENVINO_EXTRA)
    if stored in ("fp16", "int8"):
        return _stored(backend, precision, stored, records, ir, where, vouch)
    if precision == "int8":
        raise RuntimeInputError(f"{where}: an fp32 file; int8 is its calibrated int8 export (uad-export --int8)")
    if precision == "fp32":
        return Choice(_engine(backend, ir), "fp32", "fp32", "fp32 as asked")
    if precision == "bf16":
        return _bf16(backend, records, openvino, where, vouch)
    return _auto(backend, records, ir, cpu, openvino)


def _stored(backend: str, precision: str, stored: str, records, ir: bool, where: str, vouch: bool) -> Choice:
    """A quantized or half file runs as stored; asking for its precision needs a passing record."""
    if precision not in ("auto", stored):
        raise RuntimeInputError(
            f"{where}: the file is stored at {stored}; precision={precision!r} needs its fp32 export"
        )
    engine = _engine(backend, ir)
    rec = passing_record(records, stored, engine)
    if precision == stored and rec is None and vouch:
        raise RuntimeInputError(
            f"{where}: no passing {stored} accuracy record for {engine} in the file (mAP50 within "
            f"{MAX_MAP50_DROP * 100:g} points of fp32 on its validation split); {MEASURE_HINT}"
        )
    note = _vouched(rec) if rec else f"no passing accuracy record in the file; {MEASURE_HINT}"
    return Choice(engine, stored, "fp32", f"{stored} as exported ({note})")


def _bf16(backend: str, records, openvino: bool, where: str, vouch: bool) -> Choice:
    if backend == "onnxruntime":
        raise RuntimeInputError("precision 'bf16' runs in OpenVINO only (backend='openvino' or 'auto')")
    if not openvino:
        raise RuntimeInputError(OPENVINO_EXTRA)
    rec = passing_record(records, "bf16", "openvino")
    if rec is None and not vouch:
        return Choice("openvino", "bf16", "bf16", "bf16 as asked, without an accuracy record (being measured)")
    if rec is None:
        raise RuntimeInputError(
            f"{where}: no passing bf16 accuracy record in the file (mAP50 within {MAX_MAP50_DROP * 100:g} points "
            f"of fp32 on its validation split, measured on a CPU with native bf16); {MEASURE_HINT}, or use fp32"
        )
    return Choice("openvino", "bf16", "bf16", f"bf16 as asked ({_vouched(rec)})")


def _auto(backend: str, records, ir: bool, cpu: CpuInfo, openvino: bool) -> Choice:
    engine = _engine(backend, ir)
    rec = passing_record(records, "bf16", "openvino")
    if backend in ("auto", "openvino"):
        if not cpu.native_bf16:
            why = "this CPU has no native bf16 (avx512_bf16 or amx_bf16), so bf16 would not be faster"
        elif not openvino:
            why = "bf16 runs in OpenVINO, which is not installed (pip install 'uadlib[openvino]')"
        elif rec is None:
            why = f"the file has no passing bf16 accuracy record ({MEASURE_HINT})"
        else:
            return Choice("openvino", "bf16", "bf16", f"bf16 in OpenVINO: native bf16 on this CPU, {_vouched(rec)}")
    else:
        why = "bf16 runs in OpenVINO only"
    level = ", level with OpenVINO at fp32" if engine == "onnxruntime" and backend == "auto" else ""
    return Choice(engine, "fp32", "fp32", f"fp32 in {engine}{level}: {why}")
