"""What fp16 and int8 cost a trained detector: file size, onnxruntime latency and mAP, side by side in one run.

    python benchmarks/quantize.py [--weights uad-yolov8-flight.pt] [--data synth-flight.yaml] [--imgsz 320]
                                  [--calib-images 64] [--threads 2] [--rounds 20] [--json out.json]

For each checkpoint of ``--weights`` (default: the shipped UAD-YOLOv8 V4 flight detector; a
yolov8n checkpoint of your own can be added with a second ``--weights``/``--data`` pair), the
script exports three files with ``uadlib.export.export_detector`` (fp32; fp16; int8 calibrated on
``--calib-images`` images of the dataset's train split; each verified against PyTorch first),
evaluates the checkpoint and each file on the dataset's validation split with ``uadlib.val``, as
``uad-val`` does (the ONNX files through ``uadlib.runtime``'s preprocessing, decode and NMS), and times every
file in onnxruntime at batch 1: one warm-up call each, then ``--rounds`` rounds in which each file
runs once on the same letterboxed image, in the same order (interleaved, so that a change in
machine load hits all alike), sessions without busy-waiting threads. Latency is the median over
rounds; ratios are fp32's median over the variant's (above 1: faster than fp32).

``--int8-variants`` also evaluates int8 files made otherwise than the exporter's default, to show
what each choice of ``uadlib.export.quantize`` is worth (the benchmark swaps the module's
calibration percentile and the scopes it keeps in float, for that file only): the stem quantized
too; 256 calibration images; percentile 99.99; the head's prediction convs kept in float; the
whole head kept in float.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import uadlib
import uadlib.export.quantize as quantize
from uadlib.core.resources import shipped_path
from uadlib.export import export_detector
from uadlib.export.verify import file_size_mb, ort_session

PRECISIONS = ("fp32", "fp16", "int8")


def evaluate(model: str, data: str, imgsz: int, project: Path, name: str) -> dict:
    """mAP50 and mAP50-95 of ``model`` (a .pt or .onnx) on ``data``'s val split, through ``uadlib.val``."""
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the evaluation's messages and warnings are not part of the report
        try:
            results = uadlib.val(model, data, imgsz, workers=0, plots=False, project=project, name=name)
        except (FileNotFoundError, ValueError, KeyError) as e:
            raise SystemExit(f"uadlib.val {model} failed: {e}") from None
    return {"mAP50": results.map50, "mAP50-95": results.map50_95}


def time_files(files: dict[str, Path], imgsz: int, threads: int, rounds: int) -> dict[str, list[float]]:
    """Per-call milliseconds of each file, interleaved rounds (see the module docstring)."""
    sessions = {k: ort_session(p, threads=threads, spinning=False) for k, p in files.items()}
    x = np.random.default_rng(0).random((1, 3, imgsz, imgsz), dtype=np.float32)
    feeds = {k: {s.get_inputs()[0].name: x} for k, s in sessions.items()}
    times: dict[str, list[float]] = {k: [] for k in files}
    for k, s in sessions.items():
        s.run(None, feeds[k])
    for _ in range(rounds):
        for k, s in sessions.items():
            time.sleep(0.05)
            t0 = time.perf_counter()
            s.run(None, feeds[k])
            times[k].append((time.perf_counter() - t0) * 1e3)
    return times


def bench(weights: str, data: str, imgsz: int, calib_images: int, threads: int, rounds: int, work: Path) -> dict:
    files = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with contextlib.redirect_stdout(io.StringIO()):
            for precision in PRECISIONS:
                files[precision] = export_detector(
                    weights,
                    work / f"{Path(weights).stem}-{precision}.onnx",
                    imgsz=imgsz,
                    half=precision == "fp16",
                    int8=precision == "int8",
                    calib=data if precision == "int8" else None,
                    calib_images=calib_images,
                )
    pt = {"size_mb": file_size_mb(_checkpoint(weights)), **evaluate(weights, data, imgsz, work, "pt")}
    rows = {"torch (.pt)": pt}
    times = time_files(files, imgsz, threads, rounds)
    for precision, path in files.items():
        rows[precision] = {
            "size_mb": file_size_mb(path),
            **evaluate(str(path), data, imgsz, work, precision),
            "ms": statistics.median(times[precision]),
            "ms_min": min(times[precision]),
        }
    return rows


def _scopes_with(extra):
    """``quantize.float_scopes`` with the scopes ``extra(model, default_subtrees)`` returns instead."""
    default = quantize.float_scopes

    def scopes(model):
        subtrees, own = default(model)
        return sorted(extra(model, set(subtrees))), own

    return scopes


def _head_name(model) -> str:
    return next(n for n, m in model.named_modules() if m is model.head)


def _stem_name(model) -> str:
    stem = next(iter(model.get_submodule("model").children()))
    return next(n for n, m in model.named_modules() if m is stem)


def _prediction_convs(model) -> set[str]:
    head = _head_name(model)
    return {f"{head}.{b}.{i}.{len(seq) - 1}" for b in ("cv2", "cv3") for i, seq in enumerate(getattr(model.head, b))}


INT8_VARIANTS = {  # name -> (calibration images, percentile, float scopes given the default ones)
    "stem quantized": (64, None, lambda m, s: s - {_stem_name(m)}),
    "256 calibration images": (256, None, None),
    "percentile 99.99": (64, 99.99, None),
    "head prediction convs float": (64, None, lambda m, s: s | _prediction_convs(m)),
    "whole head float": (64, None, lambda m, s: s | {_head_name(m)}),
}


def int8_variants(weights: str, data: str, imgsz: int, work: Path) -> dict:
    rows = {}
    default_scopes, default_pct = quantize.float_scopes, quantize.CALIB_PERCENTILE
    for i, (name, (images, pct, scopes)) in enumerate(INT8_VARIANTS.items()):
        quantize.CALIB_PERCENTILE = pct or default_pct
        quantize.float_scopes = _scopes_with(scopes) if scopes else default_scopes
        try:
            with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
                warnings.simplefilter("ignore")
                path = export_detector(
                    weights, work / f"variant{i}.onnx", imgsz=imgsz, int8=True, calib=data, calib_images=images
                )
        finally:
            quantize.float_scopes, quantize.CALIB_PERCENTILE = default_scopes, default_pct
        rows[name] = {"size_mb": file_size_mb(path), **evaluate(str(path), data, imgsz, work, f"variant{i}")}
    return rows


def _checkpoint(weights: str) -> Path:
    """The file itself, or the shipped checkpoint a bare name stands for (as uad-val reads it)."""
    return shipped_path("weights", weights) or Path(weights)


def report(weights: str, data: str, rows: dict) -> str:
    fp32 = rows["fp32"]
    lines = [
        f"{weights} on {data}",
        "| file | size (MB) | mAP50 | mAP50-95 | ORT latency (ms, median / min) | speed vs fp32 |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        if "ms" in r:
            timing = f"{r['ms']:.1f} / {r['ms_min']:.1f}"
            ratio = f"{fp32['ms'] / r['ms']:.2f}x"
        else:
            timing, ratio = "-", "-"
        lines.append(f"| {name} | {r['size_mb']:.2f} | {r['mAP50']:.3f} | {r['mAP50-95']:.3f} | {timing} | {ratio} |")
    change = {k: 100 * (rows[k]["mAP50"] - fp32["mAP50"]) for k in ("fp16", "int8")}
    lines.append(f"mAP50 against fp32: fp16 {change['fp16']:+.1f} points, int8 {change['int8']:+.1f} points")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--weights", action="append", help="checkpoint (repeatable; default uad-yolov8-flight.pt)")
    ap.add_argument("--data", action="append", help="its dataset YAML (one per --weights; default synth-flight.yaml)")
    ap.add_argument("--imgsz", type=int, default=320)
    ap.add_argument("--calib-images", type=int, default=64)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--int8-variants", action="store_true", help="also evaluate int8 files made other ways")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    args = ap.parse_args()
    weights = args.weights or ["uad-yolov8-flight.pt"]
    data = args.data or ["synth-flight.yaml"] * len(weights)
    if len(data) != len(weights):
        ap.error("give one --data per --weights")
    print(f"imgsz {args.imgsz}, batch 1, {args.threads} onnxruntime threads, {args.rounds} interleaved rounds")
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for i, (w, d) in enumerate(zip(weights, data, strict=True)):
            work = Path(tmp) / str(i)
            work.mkdir()
            rows = bench(w, d, args.imgsz, args.calib_images, args.threads, args.rounds, work)
            print(report(w, d, rows), flush=True)
            out[w] = {"data": d, "rows": rows}
            if args.int8_variants:
                variants = int8_variants(w, d, args.imgsz, work)
                for name, r in variants.items():
                    print(f"int8, {name}: {r['size_mb']:.2f} MB, mAP50 {r['mAP50']:.3f}, mAP50-95 {r['mAP50-95']:.3f}")
                out[w]["int8_variants"] = variants
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
