"""``uad-avoid --sim``: the vehicle's per-frame pipeline flying a simulated course in closed loop.

Every step the simulator renders the stereo pair at the drone's pose, :class:`AvoidancePipeline` (the
code ``uad-avoid`` runs on files: SGBM, the detector, Algorithms 2 and 1) decides, and the command
moves the drone (:func:`uadlib.sim.flight.simulate_flight`). The run folder gets what a file run gets
plus, with ``--save-frames``, the rendered pairs (``left/``, ``right/``, ``calib.yaml``: ``uad-avoid
left right --calib calib.yaml`` replays them), ``flight.json`` (the flight's metrics) and ``flight.png`` (the top view).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from uadlib.avoid.config import AvoidanceConfig
from uadlib.avoid.pipeline import AvoidancePipeline, FrameOutcome
from uadlib.avoid.record import AvoidRecorder
from uadlib.core.files import atomic_write
from uadlib.sim.flight import FlightConfig, drone_planner_config, simulate_flight
from uadlib.sim.flight_course import make_course
from uadlib.sim.flight_perception import TruthDetector
from uadlib.sim.obstacle_world import StereoFrame
from uadlib.stereo import save_calibration


class _TruthBoxes:
    """The detector stand-in for ``--truth``: the true boxes of the frame being decided (set by ``decide``)."""

    def __init__(self, seed: int):
        self.detector, self.rng = TruthDetector(), np.random.default_rng(seed)
        self.frame: StereoFrame | None = None

    def __call__(self, image: np.ndarray) -> list:
        assert self.frame is not None  # decide() sets it before the pipeline runs
        return self.detector.detect(self.frame, self.rng)


def run_sim(args, save_dir: Path, config: AvoidanceConfig, detector, emit) -> dict[str, Any]:
    """Fly course ``args.seed`` with ``detector`` (a ``uadlib.runtime.Detector``) or, when None, the true boxes."""
    flight = FlightConfig(render_images=True, seed=args.seed, max_steps=args.max_steps)
    rig = flight.rig
    calibration = rig.calibration()
    body = drone_planner_config(flight.limits)  # the centre region holds what this drone sweeps
    planner_config = dataclasses.replace(config, drone_width_m=body.drone_width_m, drone_height_m=body.drone_height_m)
    truth = _TruthBoxes(args.seed) if detector is None else None
    detector = detector if truth is None else truth
    label = "ground-truth boxes" if truth is not None else str(args.model)
    pipeline = AvoidancePipeline(detector, calibration, planner_config)
    recorder = AvoidRecorder(save_dir, draw=not args.no_draw, video=args.video, fps=1.0 / flight.dt_s)
    if args.save_frames:
        save_calibration(calibration, save_dir / "calib.yaml")
        for side in ("left", "right"):
            (save_dir / side).mkdir(exist_ok=True)

    last: list[FrameOutcome] = []

    def decide(frame: StereoFrame) -> FrameOutcome:
        if truth is not None:
            truth.frame = frame
        last[:] = [pipeline(frame.left, frame.right)]
        return last[0]

    def on_step(step: int, frame: StereoFrame, *_: Any) -> None:
        name = f"{step:06d}"
        outcome = last[0]
        if args.save_frames:
            cv2.imwrite(str(save_dir / "left" / f"{name}.png"), frame.left)
            cv2.imwrite(str(save_dir / "right" / f"{name}.png"), frame.right)
        emit(recorder.write(name, outcome), args.quiet)

    start = time.perf_counter()
    try:
        result = simulate_flight(make_course(args.seed), config=flight, on_step=on_step, decide=decide)
    finally:
        seconds = round(time.perf_counter() - start, 2)
    metrics = result.summary()
    with atomic_write(save_dir / "flight.json", "w", fsync=False, encoding="utf-8") as f:
        f.write(json.dumps(metrics, indent=2, default=float) + "\n")
    plotted = _plot(result, save_dir / "flight.png")
    report = [
        f"flight: course {args.seed}, {label}: {result.outcome}, {metrics['completion']:.0%} of the path, "
        f"min clearance {metrics['min_clearance_m']:.2f} m, collisions {int(result.collided)}"
        + (f"; top view {plotted}" if plotted else ""),
    ]
    if truth is None:
        size = Path(args.model).stat().st_size / 1e6  # MB as uad-export and the profiler count them
        recorded = (getattr(detector, "metadata", None) or {}).get("checkpoint_metrics") or {}
        detect_ms = recorder.summary()["mean_ms"]["detect"]
        line = f"detector: {Path(args.model).name}, {size:.2f} MB, {1e3 / max(detect_ms, 1e-6):.1f} frames/s"
        if recorded.get("map50") is not None:
            line += f", mAP50 {recorded['map50']:.3f} / mAP50-95 {recorded.get('map50_95', float('nan')):.3f}"
            line += " (its validation when trained)"
        report.append(line)
    return recorder.close(seconds=seconds, model=label, flight=metrics, report=report)


def _plot(result, path: Path) -> Path | None:
    """The flight's top view, or None without matplotlib (an optional dependency)."""
    from uadlib.sim.flight_plots import plot_flight

    try:
        plot_flight(result, path, title=f"course {result.course.seed}: {result.outcome}")
    except ImportError:
        return None
    return path
