"""Checking an exported detector against PyTorch: per-group relative error, correlation, latency.

A detector's output is (B, 4 + nc [+ 1], A); its channels fall into groups that live on different
scales: ``boxes`` (the first 4 channels, pixels), ``scores`` (the nc class channels, in [0, 1]) and,
for OBB, ``angle`` (the last channel, radians).  The error of a group is

    rel = max |onnx - torch| / max(max |torch|, 1)          (over the group's channels, all anchors)

so boxes are compared relative to the largest box coordinate (1e-4 of a 640 px input is 0.064 px)
and scores and angles, whose magnitudes are about 1, absolutely.
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

import numpy as np

# Bounds of the relative error per group, by precision (docs/export.md has the measurements).
TOLERANCE = {"fp32": 1e-4, "fp16": 1e-2}
# int8 is checked for sanity, not parity: every group's correlation with fp32 must reach this.
INT8_MIN_CORRELATION = 0.9


class VerificationError(ValueError):
    """The exported file does not reproduce the PyTorch model (or does not run)."""


def output_groups(nc: int, channels: int, end2end: bool = False) -> dict[str, slice]:
    """Channel groups of a (B, 4 + nc [+ 1], A) detector output, or of an end-to-end output seen as
    (B, 6, max_det) (:mod:`uadlib.ops.end2end`: boxes, score, class id)."""
    if end2end:
        if channels != 6:
            raise VerificationError(f"end-to-end output has {channels} values per detection; expected 6")
        return {"boxes": slice(0, 4), "scores": slice(4, 5), "classes": slice(5, 6)}
    groups = {"boxes": slice(0, 4), "scores": slice(4, 4 + nc)}
    if channels == 4 + nc + 1:
        groups["angle"] = slice(4 + nc, channels)
    elif channels != 4 + nc:
        raise VerificationError(f"output has {channels} channels; a detector with nc={nc} has {4 + nc} or {5 + nc}")
    return groups


def _channels_first(got: np.ndarray, want: np.ndarray, end2end: bool) -> tuple[np.ndarray, np.ndarray]:
    """End-to-end (B, max_det, 6) outputs as (B, 6, max_det), so groups are axis-1 slices as for the rest."""
    return (got.transpose(0, 2, 1), want.transpose(0, 2, 1)) if end2end else (got, want)


def match_end2end_rows(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """``got`` (B, k, 6) end-to-end rows reordered to pair with ``want``'s: each row of ``want`` takes
    the row of ``got`` nearest to it (boxes relative to the image scale, score, and class id).

    Both sides sort by score, so two near-equal scores may trade places between PyTorch and
    onnxruntime (an untrained model has many); pairing rows before comparing keeps such a swap,
    which changes no detection, from reading as an error.
    """
    if got.shape != want.shape:
        raise VerificationError(f"output shape {got.shape}, PyTorch gives {want.shape}")
    scale = max(float(np.abs(want[..., :4]).max()) if want.size else 1.0, 1.0)
    diff = np.abs(got[:, :, None].astype(np.float64) - want[:, None].astype(np.float64))  # (B, k, k, 6)
    cost = diff[..., :4].sum(-1) / scale + diff[..., 4] + 1e3 * diff[..., 5]
    nearest = np.nan_to_num(cost, nan=np.inf).argmin(1)  # (B, k): the got row of each want row
    return np.take_along_axis(got, nearest[..., None], 1)


def relative_errors(got: np.ndarray, want: np.ndarray, nc: int, end2end: bool = False) -> dict[str, float]:
    """``max |got - want| / max(max |want|, 1)`` per channel group (see the module docstring)."""
    if got.shape != want.shape:
        raise VerificationError(f"output shape {got.shape}, PyTorch gives {want.shape}")
    got, want = _channels_first(got, want, end2end)
    out = {}
    for name, sl in output_groups(nc, want.shape[1], end2end).items():
        g, w = got[:, sl].astype(np.float64), want[:, sl].astype(np.float64)
        if not np.isfinite(g).all():
            out[name] = float("inf")
            continue
        out[name] = float(np.abs(g - w).max() / max(np.abs(w).max(), 1.0)) if w.size else 0.0
    return out


def correlations(got: np.ndarray, want: np.ndarray, nc: int, end2end: bool = False) -> dict[str, float]:
    """Pearson correlation of every channel group over all its values (1.0 for a constant pair)."""
    got, want = _channels_first(got, want, end2end)
    out = {}
    for name, sl in output_groups(nc, want.shape[1], end2end).items():
        g, w = got[:, sl].ravel().astype(np.float64), want[:, sl].ravel().astype(np.float64)
        if not np.isfinite(g).all():
            out[name] = float("nan")
        elif g.std() == 0 or w.std() == 0:
            out[name] = 1.0 if np.allclose(g, w, atol=1e-6) else 0.0
        else:
            out[name] = float(np.corrcoef(g, w)[0, 1])
    return out


def ort_session(path: str | os.PathLike, threads: int | None = None, spinning: bool = True):
    """An onnxruntime CPU session, as the runtime opens one (:func:`uadlib.runtime.backends.onnxruntime.session`):
    ``threads`` intra-op threads (None or 0: onnxruntime's default); ``spinning=False`` stops the worker
    threads from busy-waiting after a run (fairer when other work shares the cores, as in an interleaved
    benchmark). A file onnxruntime cannot load raises :class:`VerificationError`.
    """
    from uadlib.runtime.backends.onnxruntime import session
    from uadlib.runtime.errors import RuntimeInputError

    try:
        return session(Path(path), threads or None, None, spinning)
    except RuntimeInputError as e:
        raise VerificationError(str(e)) from None


def run_onnx(session, images: np.ndarray) -> np.ndarray:
    """The detector output of ``images`` (B, 3, H, W) float32, batch by batch for a fixed-batch file."""
    inp = session.get_inputs()[0]
    fixed = inp.shape[0] if isinstance(inp.shape[0], int) else None
    if fixed is None or fixed == images.shape[0]:
        return session.run(None, {inp.name: images})[0]
    if images.shape[0] % fixed:
        raise VerificationError(f"the file takes batches of {fixed}, got {images.shape[0]} images")
    parts = [session.run(None, {inp.name: images[i : i + fixed]})[0] for i in range(0, images.shape[0], fixed)]
    return np.concatenate(parts, 0)


def compare(
    path: str | os.PathLike,
    reference: np.ndarray,
    images: np.ndarray,
    nc: int,
    precision: str = "fp32",
    tolerance: float | None = None,
    end2end: bool = False,
) -> dict:
    """Run ``path`` on ``images`` and compare with ``reference`` (the PyTorch fp32 output).

    ``end2end``: the outputs are (B, max_det, 6) end-to-end detections, compared row by row after
    :func:`match_end2end_rows` pairs them.

    Returns the verification record (plain data): per-group relative error and correlation, the
    largest absolute difference, the bound and whether it held.  Raises :class:`VerificationError`
    when fp32/fp16 exceed their bound (``tolerance`` or :data:`TOLERANCE`) or int8 correlates
    worse than :data:`INT8_MIN_CORRELATION` with fp32.
    """
    got = run_onnx(ort_session(path), images)
    if end2end:
        got = match_end2end_rows(got, reference)
    rel = relative_errors(got, reference, nc, end2end)
    corr = correlations(got, reference, nc, end2end)
    finite = bool(np.isfinite(got).all())
    record = {
        "precision": precision,
        "images": int(images.shape[0]),
        "max_abs_diff": float(np.abs(got - reference).max()) if finite else float("inf"),
        "relative_error": rel,
        "correlation": corr,
    }
    if precision == "int8":
        record["min_correlation"] = INT8_MIN_CORRELATION
        bad = {k: v for k, v in corr.items() if not v >= INT8_MIN_CORRELATION}
        if bad or not finite:
            raise VerificationError(
                f"{path}: int8 output correlates poorly with fp32 ({_fmt(corr)}; need >= {INT8_MIN_CORRELATION} each)"
            )
        return record
    bound = TOLERANCE[precision] if tolerance is None else float(tolerance)
    record["tolerance"] = bound
    bad = {k: v for k, v in rel.items() if not v <= bound}
    if bad or not finite:
        raise VerificationError(
            f"{path}: {precision} ONNX output differs from PyTorch: relative error "
            f"{_fmt(rel)} (bound {bound:g}; max |diff| {record['max_abs_diff']:.3g})"
        )
    return record


def _fmt(values: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.3g}" for k, v in values.items())


def ort_latency(path: str | os.PathLike, threads: int | None = None, runs: int = 20, warmup: int = 3) -> dict:
    """Median wall-clock latency of one ``session.run`` on a random input at the file's shape.

    A dynamic batch axis is run at batch 1.  Returns ``{"ms": median, "batch": b, "threads": t}``.
    """
    session = ort_session(path, threads)
    inp = session.get_inputs()[0]
    shape = [d if isinstance(d, int) else 1 for d in inp.shape]
    x = np.random.default_rng(0).random(shape, dtype=np.float32)
    for _ in range(warmup):
        session.run(None, {inp.name: x})
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        session.run(None, {inp.name: x})
        times.append(time.perf_counter() - t0)
    return {"ms": statistics.median(times) * 1e3, "batch": shape[0], "threads": threads or 0}


def file_size_mb(path: str | os.PathLike) -> float:
    return Path(path).stat().st_size / 1e6
