"""The frame budget of uad-avoid end to end at 640x480: rectify, SGBM, detect, Algorithms 2 and 1.

    python benchmarks/avoid.py [--threads 2] [--frames 20] [--imgsz 320 640] [--weights W.pt] [--json out.json]

Frames come from the avoidance simulator (uadlib.worlds.obstacles, 640x480, f = 700 px, B = 0.12 m,
random courses of poles, trees, people, cars), seen through a stereo rig with a little lens distortion
and a 0.5 degree toe-in, so rectification does real work as it does on a physical rig. Every frame
runs through uadlib.avoid.pipeline.AvoidancePipeline, the code uad-avoid runs. The detector is
UAD-YOLOv8 (V4) exported to ONNX (onnxruntime, ``--threads`` intra-op threads; OpenCV gets the same
thread count) at each ``--imgsz``; yolov8n in onnxruntime and V4 in PyTorch eager run the same frames
as the alternatives. Weights: ``--weights`` (a V4 checkpoint; default the shipped
uad-yolov8-flight.pt when present, else random weights: the timing of a fixed-size network does not
depend on its weights, only NMS sees more or fewer candidates).

Timing: one warm-up frame per variant, then the frames interleaved across variants (a change in
machine load hits all alike); per stage the median over frames; frames per second = 1000 / the
median total. Ratios are against the V4-in-onnxruntime pipeline at the first --imgsz.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import tempfile
import warnings
from pathlib import Path

import cv2
import numpy as np
import torch

from uadlib import build_model
from uadlib.avoid.pipeline import STAGES, AvoidancePipeline
from uadlib.core.resources import shipped_path
from uadlib.export import export_detector
from uadlib.models import load_model
from uadlib.models.predictor import TorchDetector
from uadlib.runtime import Detector
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.stereo import StereoCalibration
from uadlib.worlds.obstacles import Pose, StereoRig, random_obstacles, render_stereo


def raw_rig(rig: StereoRig) -> StereoCalibration:
    """The ideal rig with a little radial distortion and the right camera toed in by 0.5 degrees: the
    calibration of a real pair, whose images need remapping before SGBM."""
    ideal = rig_calibration(rig)
    D = np.array([-0.05, 0.01, 0.0, 0.0, 0.0])
    angle = np.deg2rad(0.5)
    R = np.array([[np.cos(angle), 0, -np.sin(angle)], [0, 1, 0], [np.sin(angle), 0, np.cos(angle)]])
    R2 = R.T  # rotating the right camera back makes the pair parallel again
    return dataclasses.replace(ideal, D1=D, D2=D, R=R, R2=R2)


def frames(rig: StereoRig, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for i in range(n):
        rng = np.random.default_rng([7, i])
        obstacles = random_obstacles(rng, n=(4, 10), distance=(2.0, 14.0))
        f = render_stereo(obstacles, rig, Pose(altitude=1.5), seed=i)
        out.append((f.left, f.right))
    return out


def v4_model(weights: str | None):
    path = weights or shipped_path("weights", "uad-yolov8-flight.pt")
    if path:
        return load_model(path), f"weights {Path(path).name}"
    torch.manual_seed(0)
    model = build_model("uad-yolov8-v4.yaml", nc=4).eval()
    model.names = ["pole", "tree", "car", "person"]
    return model, "random weights"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--imgsz", type=int, nargs="+", default=[320, 640])
    ap.add_argument("--weights", default=None, help="a UAD-YOLOv8 (V4) checkpoint")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    rig = StereoRig()
    calib = raw_rig(rig)
    pairs = frames(rig, args.frames)
    v4, source = v4_model(args.weights)
    torch.manual_seed(0)
    v8n = build_model("yolov8n.yaml", nc=4).eval()
    v8n.names = list(v4.names)
    variants: dict[str, AvoidancePipeline] = {}
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for size in args.imgsz:
            onnx = export_detector(v4, Path(tmp) / f"v4-{size}.onnx", imgsz=size)
            variants[f"UAD-YOLOv8 ORT {size}"] = AvoidancePipeline(Detector(onnx, threads=args.threads), calib)
            onnx = export_detector(v8n, Path(tmp) / f"v8n-{size}.onnx", imgsz=size)
            variants[f"yolov8n ORT {size}"] = AvoidancePipeline(Detector(onnx, threads=args.threads), calib)
        variants[f"UAD-YOLOv8 torch eager {args.imgsz[0]}"] = AvoidancePipeline(
            TorchDetector(v4, imgsz=args.imgsz[0], threads=args.threads), calib
        )
        times: dict[str, list[dict[str, float]]] = {k: [] for k in variants}
        with torch.inference_mode():
            for pipeline in variants.values():
                pipeline(*pairs[0])
            for left, right in pairs:
                for name, pipeline in variants.items():
                    times[name].append(pipeline(left, right).timings)
    print(
        f"uad-avoid frame budget, 640x480 stereo, {args.frames} frames, {args.threads} threads, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; V4 {source}"
    )
    header = "| pipeline | " + " | ".join(f"{s} ms" for s in STAGES) + " | total ms | frames/s | ratio |"
    print(header)
    print("|" + "---|" * (len(STAGES) + 4))
    base = None
    rows = {}
    for name, ts in times.items():
        med = {s: statistics.median(t[s] for t in ts) for s in STAGES}
        total = statistics.median(sum(t.values()) for t in ts)
        base = base or total
        rows[name] = {**med, "total": total, "fps": 1e3 / total, "ratio": total / base}
        cells = " | ".join(f"{med[s]:.1f}" for s in STAGES)
        print(f"| {name} | {cells} | {total:.1f} | {1e3 / total:.1f} | {total / base:.2f}x |")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
