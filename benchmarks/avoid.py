"""The frame budget of uad-avoid end to end at 640x480, the pipeline before and after its speed levers.

    python benchmarks/avoid.py [--threads 2] [--course 2 | --random] [--frames N] [--rounds 2] [--rectify]
                               [--weights W.pt] [--json out.json]

Frames come from the avoidance simulator (uadlib.worlds.obstacles, 640x480, f = 700 px, B = 0.12 m), the
rig of ``uad-avoid --sim`` (ideal: rectification is skipped): by default the pairs of a flight of course
``--course`` (2, the main job's), flown with the true boxes and the exact depth, in order; ``--random``
takes random scenes of poles, trees, people and cars 2-14 m ahead instead, where most frames need a
manoeuvre. ``--rectify`` adds a little lens distortion and a 0.5 degree toe-in so that both images are
remapped, as on a physical rig. Every frame runs through uadlib.avoid.pipeline.AvoidancePipeline, the
code uad-avoid runs, with UAD-YOLOv8 (V4) exported to ONNX at 240x320 (the main job's export) in
onnxruntime. Weights: ``--weights`` (a V4 checkpoint; default the shipped uad-yolov8-flight.pt when
present, else random weights: the timing of a fixed-size network does not depend on its weights, only
NMS sees more or fewer candidates).

The pipelines, all on the same frames:

- ``sequential``: SGBM then detection on one thread, as before (``overlap=False``); the baseline;
- ``overlapped, detector N threads``: SGBM on a worker thread while the detector runs (``overlap=True``),
  onnxruntime on ``--threads`` intra-op threads as before;
- ``overlapped, detector N/2 threads``: the same with onnxruntime on half of them
  (``--threads`` // 2), so that SGBM and the detector share the cores;
- ``..., 64 disparities``: and SGBM's range cut to the 64 disparities that reach 1.34 m (the default
  reaches 1 m with 96);
- ``..., grey SGBM`` and ``..., grey, 64 disparities``: and SGBM matching the grey images;
- ``sequential, no spinning``: the baseline with onnxruntime's workers not busy-waiting after a run
  (``Detector(spinning=False)``);
- ``depth in regions, no spinning``: detection first, then SGBM only where the planner reads depth
  (``depth="regions"``: the centre region and the boxes' samples; the whole frame for "avoid" and a
  "hover_rotate" that starts a hover), stages in turn, the detector not spinning (SGBM follows it at
  once), colour matching; and the same with grey matching (uad-avoid's default), with 64 disparities,
  and grey with 64 disparities.

Each frame also runs through the same settings' pipeline on the whole frame, stages in turn, to check
that overlapping and depth in regions change nothing: the column "= whole frame in turn" counts the
equal commands. Timing: one warm-up frame per pipeline, then ``--rounds`` passes over the frames, each
frame run by every pipeline in turn (a change in machine load hits all alike), ``--gap-ms`` (20) of idle
time after each so that one detector's spinning workers do not slow the next pipeline down; per stage the median over
frames, frames per second = 1000 / the median wall time of a frame. Ratios are the baseline's wall
time over the pipeline's (above 1: faster). On a loaded machine the absolute figures are the load's;
the ratios from one interleaved run are the comparison.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import cv2
import numpy as np
import torch

from uadlib import build_model
from uadlib.avoid.pipeline import STAGES, AvoidancePipeline, default_sgbm
from uadlib.core.resources import shipped_path
from uadlib.export import export_detector
from uadlib.models import load_model
from uadlib.runtime import Detector
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.sim.flight.course import make_course
from uadlib.sim.flight.loop import FlightConfig, drone_planner_config, simulate_flight
from uadlib.sim.flight.perception import FlightPerception
from uadlib.stereo import StereoCalibration
from uadlib.worlds.obstacles import Pose, StereoRig, random_obstacles, render_stereo

BASELINE = "sequential (before)"


def raw_rig(rig: StereoRig) -> StereoCalibration:
    """The ideal rig with a little radial distortion and the right camera toed in by 0.5 degrees: the
    calibration of a real pair, whose images need remapping before SGBM."""
    ideal = rig_calibration(rig)
    D = np.array([-0.05, 0.01, 0.0, 0.0, 0.0])
    angle = np.deg2rad(0.5)
    R = np.array([[np.cos(angle), 0, -np.sin(angle)], [0, 1, 0], [np.sin(angle), 0, np.cos(angle)]])
    R2 = R.T  # rotating the right camera back makes the pair parallel again
    return dataclasses.replace(ideal, D1=D, D2=D, R=R, R2=R2)


def flight_frames(seed: int, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The stereo pairs of a ``uad-avoid --sim`` flight of course ``seed`` (640x480), flown with the true
    boxes and the exact depth: the frames the pipeline sees in flight, in order (``n`` > 0: the first n)."""
    course = make_course(seed)
    config = FlightConfig(render_images=True, seed=seed, max_steps=n or None)
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    simulate_flight(
        course,
        FlightPerception(),
        config,
        drone_planner_config(config.limits),
        on_step=lambda step, frame, *rest: pairs.append((frame.left, frame.right)),
    )
    return pairs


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


def pipelines(onnx: Path, calib: StereoCalibration, threads: int) -> dict[str, AvoidancePipeline]:
    """The baseline and the levers, each with its own detector session."""
    base = default_sgbm(calib)
    narrow = dataclasses.replace(base, num_disparities=64)
    grey = default_sgbm(calib, grey=True)
    grey_narrow = dataclasses.replace(grey, num_disparities=64)

    def make(sgbm, overlap=True, detector_threads=threads, depth="full", spinning=True):
        detector = Detector(onnx, threads=detector_threads, spinning=spinning)
        return AvoidancePipeline(detector, calib, sgbm=sgbm, overlap=overlap, depth=depth)

    one = max(threads // 2, 1)  # the detector's share of the cores when SGBM runs beside it
    return {
        BASELINE: make(base, overlap=False),
        f"overlapped, detector {threads} threads": make(base),
        f"overlapped, detector {one} thread(s)": make(base, detector_threads=one),
        f"overlapped, detector {one}, 64 disparities": make(narrow, detector_threads=one),
        f"overlapped, detector {one}, grey SGBM": make(grey, detector_threads=one),
        f"overlapped, detector {one}, grey, 64 disparities": make(grey_narrow, detector_threads=one),
        "sequential, no spinning": make(base, overlap=False, spinning=False),
        "depth in regions, no spinning (colour)": make(base, overlap=False, depth="regions", spinning=False),
        "depth in regions, no spinning, grey (uad-avoid's)": make(grey, overlap=False, depth="regions", spinning=False),
        "depth in regions, no spinning, 64 disparities": make(narrow, overlap=False, depth="regions", spinning=False),
        "depth in regions, no spinning, grey, 64 disparities": make(
            grey_narrow, overlap=False, depth="regions", spinning=False
        ),
    }


def reference(pipeline: AvoidancePipeline) -> AvoidancePipeline:
    """The same pipeline, stages in turn on the whole frame: what its commands are checked against."""
    return AvoidancePipeline(pipeline.detector, pipeline.calibration, pipeline.planner.config, sgbm=pipeline.sgbm)


def measure(variants: dict[str, AvoidancePipeline], pairs, rounds: int, gap_s: float) -> tuple[dict, dict]:
    """Interleaved timings per pipeline; per pipeline and frame, whether its command equals that of the same
    settings run in turn on the whole frame (overlapping and depth in regions change nothing) and whether its
    action equals the baseline's. The frames go through every pipeline in their order (depth in regions
    looks at the previous command)."""
    times: dict[str, list] = {k: [] for k in variants}
    same: dict[str, list[tuple[bool, bool]]] = {k: [] for k in variants}
    references = {name: reference(p) for name, p in variants.items()}
    for pipeline in variants.values():
        pipeline(*pairs[0])
    for r in range(rounds):
        for left, right in pairs:
            for name, pipeline in variants.items():
                out = pipeline(left, right)
                times[name].append((out.timings, out.total_ms))
                time.sleep(gap_s)  # a spinning detector's workers go idle before the next pipeline runs
                if r == 0:
                    whole = references[name](left, right).command
                    time.sleep(gap_s)
                    baseline = same[BASELINE][-1][2] if name != BASELINE else out.command.action
                    # repr: a NaN distance is equal to itself there, unlike in ==
                    same[name].append((repr(whole) == repr(out.command), out.command.action == baseline, baseline))
    return times, same


def table(times: dict, same: dict) -> dict:
    header = " | ".join(f"{s} ms" for s in STAGES)
    print(f"| pipeline | {header} | frame ms | frames/s | speed-up | = whole frame in turn | action = baseline's |")
    print("|" + "---|" * (len(STAGES) + 6))
    base = statistics.median(w for _, w in times[BASELINE])
    rows = {}
    for name, ts in times.items():
        med = {s: statistics.median(t[s] for t, _ in ts) for s in STAGES}
        wall = statistics.median(w for _, w in ts)
        n = len(same[name])
        equal = f"{sum(e for e, _, _ in same[name])}/{n}"
        action = f"{sum(a for _, a, _ in same[name])}/{n}"
        rows[name] = {**med, "frame": wall, "fps": 1e3 / wall, "speedup": base / wall}
        rows[name] |= {"equal_to_sequential": equal, "action_as_baseline": action}
        cells = " | ".join(f"{med[s]:.1f}" for s in STAGES)
        print(f"| {name} | {cells} | {wall:.1f} | {1e3 / wall:.1f} | {base / wall:.2f}x | {equal} | {action} |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--course", type=int, default=2, help="frames of this course's flight (default 2, the main job's)")
    ap.add_argument("--random", action="store_true", help="random scenes instead of a flight (obstacles 2-14 m ahead)")
    ap.add_argument("--frames", type=int, default=0, help="frames (0: the whole flight; random scenes: 20)")
    ap.add_argument("--rounds", type=int, default=2, help="passes over the frames")
    ap.add_argument("--rectify", action="store_true", help="a distorted, toed-in rig: both images are remapped")
    ap.add_argument("--weights", default=None, help="a UAD-YOLOv8 (V4) checkpoint")
    ap.add_argument("--gap-ms", type=float, default=20.0, help="idle time between two pipelines' frames")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    rig = StereoRig()
    calib = raw_rig(rig) if args.rectify else rig_calibration(rig)
    pairs = frames(rig, args.frames or 20) if args.random else flight_frames(args.course, args.frames)
    where = f"{len(pairs)} random scenes" if args.random else f"course {args.course}'s flight, {len(pairs)} frames"
    v4, source = v4_model(args.weights)
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        onnx = export_detector(v4, Path(tmp) / "v4-240x320.onnx", imgsz=(240, 320))
        variants = pipelines(onnx, calib, args.threads)
        times, same = measure(variants, pairs, args.rounds, args.gap_ms / 1e3)
    for pipeline in variants.values():
        pipeline.close()
    print(
        f"uad-avoid frame, 640x480 stereo ({'remapped' if args.rectify else 'ideal'} rig), {where} x "
        f"{args.rounds} rounds, {args.threads} threads, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}; V4 {source}, onnxruntime 240x320"
    )
    rows = table(times, same)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
