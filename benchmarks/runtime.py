"""Exported detectors in every runtime backend and precision, side by side in one interleaved run.

    python benchmarks/runtime.py [--all] [--models yolov8n.yaml ...] [--imgsz 320 640] [--threads 1 2]
                                 [--precisions fp32 bf16 int8] [--calib synth-uad.yaml] [--rounds 15]
                                 [--json out.json] [--quick]

For every model (default: yolov8n, yolov8n-p2, UAD-YOLOv8 V1-V4, yolov8n-obb, yolov5s; ``--all``: the
whole zoo; random weights, nc=1, BN folded, batch 1) and input size, the verified fp32 ONNX export
(``uadlib.export.export_detector``) runs in onnxruntime and, where OpenVINO is installed, in OpenVINO
at fp32 and with the ``bf16`` inference-precision hint; with ``--calib DATA.yaml`` the calibrated
int8 export runs in onnxruntime too. Every variant runs at each thread count.

Timing: one warm-up call per configuration, then ``--rounds`` rounds in which every configuration
runs once, in the same order (interleaved: a change in machine load hits all of them alike), each
call after a 50 ms pause (onnxruntime's worker threads do not spin, so none is timed while another's
threads still run); the figure is the median over rounds. Ratios are to onnxruntime fp32 of the same
model, size and threads, paired by round (the median over rounds of the configuration's time over
the reference's in the same round, which the two run moments apart), with the interquartile range of
those per-round ratios in brackets: how far the run's noise moves the ratio. The CPU's model name and
its reduced-precision flags (avx2, avx512f, avx512_bf16, avx512_vnni, amx) are printed first, and
what OpenVINO actually computed at: on a CPU without native bf16 it runs fp32 whatever the hint says.
``--versus MODEL`` adds a second table: every other model's time over MODEL's (one of ``--models``) in
the same engine, precision, size and threads, paired by round the same way (how V4 compares with
yolov8n-p2, the same P2 layout without the research blocks). ``--quick``: yolov8n at 64 px, one
thread, two rounds (a smoke test).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from uadlib import build_model
from uadlib.export import export_detector
from uadlib.models.zoo import zoo_files
from uadlib.runtime.backends import load_backend, openvino_installed
from uadlib.runtime.backends.cpu import cpu_info

MODELS = [
    "yolov8n.yaml",
    "yolov8n-p2.yaml",
    "uad-yolov8-v1.yaml",
    "uad-yolov8-v2.yaml",
    "uad-yolov8-v3.yaml",
    "uad-yolov8-v4.yaml",
    "yolov8n-obb.yaml",
    "yolov5s.yaml",
]
PAUSE_S = 0.05
REFERENCE = ("onnxruntime", "fp32")


def variants(precisions: list[str], int8: bool) -> list[tuple[str, str]]:
    """(backend, precision) pairs to run: onnxruntime fp32 first, then what is installed and asked for."""
    out = [REFERENCE]
    if openvino_installed():
        out += [("openvino", p) for p in ("fp32", "bf16") if p in precisions]
    if int8 and "int8" in precisions:
        out.append(("onnxruntime", "int8"))
    return out


def export_files(name: str, imgsz: int, out: Path, calib: str | None, calib_images: int) -> dict[str, Path]:
    """{"fp32": file, "int8": file (with calib)} of the model ``name`` at ``imgsz``."""
    torch.manual_seed(0)
    model = build_model(name, nc=1).eval()
    stem = f"{Path(name).stem}-{imgsz}"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        files = {"fp32": export_detector(model, out / f"{stem}.onnx", imgsz=imgsz)}
        if calib:
            files["int8"] = export_detector(
                model, out / f"{stem}-int8.onnx", imgsz=imgsz, int8=True, calib=calib, calib_images=calib_images
            )
    return files


def build_runs(models, sizes, threads, pairs, out: Path, calib, calib_images) -> tuple[dict, dict]:
    """(configuration -> zero-argument call, configuration -> the precision the engine computed at)."""
    runs, computed = {}, {}
    for name in models:
        for imgsz in sizes:
            files = export_files(name, imgsz, out, calib, calib_images)
            x = np.random.default_rng(0).random((1, 3, imgsz, imgsz), dtype=np.float32)
            for t in threads:
                for backend, precision in pairs:
                    path = files["int8" if precision == "int8" else "fp32"]
                    hint = "fp32" if precision == "int8" else precision
                    # no spinning onnxruntime workers between interleaved calls (OpenVINO ignores it)
                    engine = load_backend(backend, path, t, hint, spinning=False)
                    key = (name, imgsz, t, backend, precision)
                    runs[key] = lambda e=engine, v=x: e.run(v)
                    computed[key] = "int8" if precision == "int8" else engine.precision
    return runs, computed


def time_interleaved(runs: dict, rounds: int) -> dict:
    for fn in runs.values():
        fn()  # warm-up: first calls allocate and plan
    times: dict = {k: [] for k in runs}
    for _ in range(rounds):
        for key, fn in runs.items():
            time.sleep(PAUSE_S)
            t0 = time.perf_counter()
            fn()
            times[key].append((time.perf_counter() - t0) * 1e3)
    return times


def paired_ratio(times: list[float], reference: list[float]) -> tuple[float, float, float]:
    """(median, first quartile, third quartile) of the per-round ratios ``times[i] / reference[i]``."""
    ratios = [t / r for t, r in zip(times, reference)]
    if len(ratios) < 2:
        return ratios[0], ratios[0], ratios[0]
    q1, q2, q3 = statistics.quantiles(ratios, n=4, method="inclusive")
    return q2, q1, q3


def table(times: dict, computed: dict) -> tuple[list[str], dict]:
    """Markdown rows (median ms, and the paired ratio to onnxruntime fp32 with its interquartile range)
    and the figures as plain data."""
    med = {k: statistics.median(v) for k, v in times.items()}
    pairs = list(dict.fromkeys(k[3:] for k in med))
    head = "| model | px | threads | " + " | ".join(f"{b} {p}" for b, p in pairs) + " |"
    rows = [head, "|" + "---|" * (3 + len(pairs))]
    data = []
    for name, imgsz, t in dict.fromkeys(k[:3] for k in med):
        ref = times[(name, imgsz, t, *REFERENCE)]
        cells = []
        for pair in pairs:
            key = (name, imgsz, t, *pair)
            note = f" (ran {computed[key]})" if computed[key] != pair[1] else ""
            ratio, q1, q3 = paired_ratio(times[key], ref)
            spread = "" if pair == REFERENCE else f" [{q1:.2f}-{q3:.2f}]"
            cells.append(f"{med[key]:.1f} ms, {ratio:.2f}×{spread}{note}")
            data.append({"model": name, "imgsz": imgsz, "threads": t, "backend": pair[0], "precision": pair[1]})
            data[-1].update(computed=computed[key], median_ms=med[key], ratio=ratio, ratio_iqr=[q1, q3])
            data[-1].update(min_ms=min(times[key]))
        rows.append(f"| {Path(name).stem} | {imgsz} | {t} | " + " | ".join(cells) + " |")
    return rows, {"rows": data}


def versus_table(times: dict, baseline: str) -> tuple[list[str], list[dict]]:
    """Every other model's paired ratio [interquartile range] to ``baseline`` in the same configuration."""
    pairs = list(dict.fromkeys(k[3:] for k in times))
    head = f"| model / {Path(baseline).stem} | px | threads | " + " | ".join(f"{b} {p}" for b, p in pairs) + " |"
    rows, data = [head, "|" + "---|" * (3 + len(pairs))], []
    for name, imgsz, t in dict.fromkeys(k[:3] for k in times):
        if name == baseline:
            continue
        cells = []
        for pair in pairs:
            ratio, q1, q3 = paired_ratio(times[(name, imgsz, t, *pair)], times[(baseline, imgsz, t, *pair)])
            cells.append(f"{ratio:.2f}× [{q1:.2f}-{q3:.2f}]")
            data.append({"model": name, "versus": baseline, "imgsz": imgsz, "threads": t, "backend": pair[0]})
            data[-1].update(precision=pair[1], ratio=ratio, ratio_iqr=[q1, q3])
        rows.append(f"| {Path(name).stem} | {imgsz} | {t} | " + " | ".join(cells) + " |")
    return rows, data


def header(args, rounds: int) -> str:
    import onnxruntime

    ov = "not installed"
    if openvino_installed():
        import openvino

        ov = openvino.__version__.split("-")[0]
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    return (
        f"# CPU: {cpu_info().describe()}\n"
        f"# {platform.machine()}, {os.cpu_count()} CPUs, load average {load} at the start; onnxruntime "
        f"{onnxruntime.__version__}, OpenVINO {ov}, torch {torch.__version__}; batch 1, {rounds} interleaved "
        f"rounds, median ms and the ratio to onnxruntime fp32 paired by round [its interquartile range]"
    )


def parse(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=MODELS)
    ap.add_argument("--all", action="store_true", help="every zoo config (each base file's first scale)")
    ap.add_argument("--imgsz", type=int, nargs="+", default=[320, 640])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--precisions", nargs="+", default=["fp32", "bf16", "int8"], choices=("fp32", "bf16", "int8"))
    ap.add_argument("--calib", default=None, help="dataset YAML of int8 calibration images (no int8 without it)")
    ap.add_argument("--calib-images", type=int, default=32)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--json", default=None, help="also write every figure to this JSON file")
    ap.add_argument("--out-dir", default=None, help="keep the exported files here (default: a temporary folder)")
    ap.add_argument("--versus", default=None, help="also each model's time over this model's (one of --models)")
    ap.add_argument("--quick", action="store_true", help="smoke test: yolov8n, 64 px, one thread, two rounds")
    args = ap.parse_args(argv)
    if args.all:
        args.models = list(zoo_files())
    if args.quick:
        args.models, args.imgsz, args.threads, args.rounds = ["yolov8n.yaml"], [64], [1], 2
    if args.versus is not None and args.versus not in args.models:  # after --all and --quick set them
        ap.error(f"--versus {args.versus} is not one of the models run ({', '.join(args.models)})")
    return args


def main(argv=None) -> int:
    args = parse(argv)
    torch.set_num_threads(1)  # the exports; the engines get their own thread counts
    print(header(args, args.rounds))
    with tempfile.TemporaryDirectory(prefix="uadlib-backends-") as tmp:
        out = Path(args.out_dir or tmp)
        out.mkdir(parents=True, exist_ok=True)
        pairs = variants(args.precisions, args.calib is not None)
        runs, computed = build_runs(args.models, args.imgsz, args.threads, pairs, out, args.calib, args.calib_images)
        times = time_interleaved(runs, args.rounds)
        rows, data = table(times, computed)
    print("\n".join(rows))
    if args.versus:
        versus, data["versus"] = versus_table(times, args.versus)
        print("\n" + "\n".join(versus))
    if args.json:
        Path(args.json).write_text(json.dumps({"cpu": cpu_info().describe(), **data}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
