"""The main job's flight as one call: the vehicle's per-frame pipeline flying a simulated course.

Every step the course is rendered at the drone's pose, :class:`~uadlib.avoid.pipeline.AvoidancePipeline`
(the code ``uad-avoid`` runs on files: SGBM, the detector, Algorithms 2 and 1) decides, and the
command moves the drone (:func:`uadlib.sim.flight.loop.simulate_flight`). :func:`fly_course` writes the
run folder a file run gets (``commands.jsonl``, the overlays or ``overlay.mp4``, ``summary.json``) plus
``flight.json`` (the flight's metrics), ``flight.png`` (the top view, with matplotlib) and, with
``save_frames``, the rendered pairs (``left/``, ``right/``, ``calib.yaml``: ``uad-avoid left right
--calib calib.yaml`` replays them). ``uad-avoid --sim`` is this function behind a parser.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from uadlib.avoid.config import AvoidanceConfig
from uadlib.avoid.pipeline import AvoidancePipeline, FrameOutcome
from uadlib.avoid.record import AvoidRecorder
from uadlib.avoid.settings import SGBMSettings
from uadlib.core.files import write_json
from uadlib.runtime.results import Detection
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.sim.flight.course import make_course
from uadlib.sim.flight.loop import FlightConfig, FlightResult, drone_planner_config, simulate_flight
from uadlib.sim.flight.perception import TruthDetector
from uadlib.stereo import save_calibration
from uadlib.worlds.obstacles import StereoFrame

TRUTH_LABEL = "ground-truth boxes"  # the detector's name in the report when the true boxes fly

ImageDetector = Callable[[np.ndarray], Sequence[Any]]  # image (H, W, 3) uint8 BGR -> detections with xyxy, cls


@dataclass(frozen=True)
class FlightReport:
    """What :func:`fly_course` returns.

    Attributes:
        save_dir: the run folder.
        result: the flight itself (states, commands, metrics).
        summary: the contents of ``summary.json``: frames, commands per action, mean ms per stage, the
            flight's metrics (``flight``) and the end-of-run report lines (``report``).
        top_view: ``flight.png``, or None without matplotlib.
    """

    save_dir: Path
    result: FlightResult
    summary: dict[str, Any]
    top_view: Path | None

    @property
    def report(self) -> list[str]:
        """The end-of-run lines: the flight's outcome, then the detector's size and speed."""
        return list(self.summary.get("report", []))


class _TruthBoxes:
    """The detector stand-in without a model: the true boxes of the frame being decided (set by ``decide``)."""

    def __init__(self, seed: int):
        self.detector, self.rng = TruthDetector(), np.random.default_rng(seed)
        self.frame: StereoFrame | None = None

    def __call__(self, image: np.ndarray) -> list[Detection]:
        assert self.frame is not None  # decide() sets it before the pipeline runs
        return self.detector.detect(self.frame, self.rng)


def _load_detector(model: str | Path) -> Any:
    from uadlib.runtime import Detector  # onnxruntime loads only when a model flies

    return Detector(model, spinning=False)  # the frame's SGBM runs on the same cores (docs/avoid.md)


def fly_course(
    model: str | Path | None,
    save_dir: str | Path,
    seed: int = 0,
    *,
    suite: str = "standard",
    detector: ImageDetector | None = None,
    config: AvoidanceConfig | None = None,
    sgbm: SGBMSettings | None = None,
    max_steps: int | None = None,
    draw: bool = True,
    video: bool = False,
    save_frames: bool = False,
    on_frame: Callable[[dict[str, Any]], None] | None = None,
) -> FlightReport:
    """Fly course ``seed`` of ``suite`` (``"standard"``, or ``"hard"``: :func:`make_course`) with the exported
    detector ``model`` and write the run folder ``save_dir``.

    ``model`` None flies the ground-truth boxes instead. ``detector`` (a ``uadlib.runtime.Detector`` or any
    callable image -> detections) replaces loading ``model`` (which then only names it in the report);
    ``config`` is the planner's (default :class:`AvoidanceConfig`), its drone size replaced by the simulated
    drone's; ``sgbm`` the depth stage's (default ``SGBMSettings()``: uad-avoid's, SGBM only where the
    planner reads depth). ``draw`` / ``video`` choose the overlays, ``save_frames`` also
    writes the rendered pairs, and ``on_frame`` receives each frame's JSON record as it is written.
    """
    save_dir = Path(save_dir)
    course = make_course(seed, suite=suite)  # a bad suite is one line before anything loads
    truth: _TruthBoxes | None = None
    flown: ImageDetector
    if detector is not None:
        flown = detector
    elif model is not None:
        flown = detector = _load_detector(model)
    else:
        flown = truth = _TruthBoxes(seed)
    flight = FlightConfig(render_images=True, seed=seed, max_steps=max_steps)
    calibration = rig_calibration(flight.rig)
    body = drone_planner_config(flight.limits)  # the centre region holds what this drone sweeps
    planner_config = dataclasses.replace(
        config or AvoidanceConfig(), drone_width_m=body.drone_width_m, drone_height_m=body.drone_height_m
    )
    sgbm = sgbm or SGBMSettings()
    pipeline = AvoidancePipeline(flown, calibration, planner_config, sgbm=sgbm.config(calibration), depth=sgbm.depth)
    recorder = AvoidRecorder(save_dir, draw=draw, video=video, fps=1.0 / flight.dt_s)
    if save_frames:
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
        if save_frames:
            cv2.imwrite(str(save_dir / "left" / f"{name}.png"), frame.left)
            cv2.imwrite(str(save_dir / "right" / f"{name}.png"), frame.right)
        record = recorder.write(name, last[0])
        if on_frame is not None:
            on_frame(record)

    start = time.perf_counter()
    try:
        result = simulate_flight(course, config=flight, on_step=on_step, decide=decide)
    finally:
        seconds = round(time.perf_counter() - start, 2)
    metrics = result.summary()
    write_json(save_dir / "flight.json", metrics)  # strict JSON: a metric with no value (NaN) is null
    top_view = _plot(result, save_dir / "flight.png")
    label = TRUTH_LABEL if truth is not None else str(model if model is not None else type(detector).__name__)
    report = [_flight_line(result, metrics, seed, label, top_view)]
    if truth is None:
        report.append(_detector_line(model, detector, recorder.summary()["mean_ms"]["detect"]))
    summary = recorder.close(seconds=seconds, model=label, flight=metrics, report=report)
    return FlightReport(save_dir, result, summary, top_view)


def _flight_line(result: FlightResult, metrics: dict[str, Any], seed: int, label: str, top_view: Path | None) -> str:
    return (
        f"flight: course {seed}, {label}: {result.outcome}, {metrics['completion']:.0%} of the path, "
        f"min clearance {metrics['min_clearance_m']:.2f} m, collisions {int(result.collided)}"
        + (f"; top view {top_view}" if top_view else "")
    )


def _detector_line(model: str | Path | None, detector: object, detect_ms: float) -> str:
    """The detector's file, size (MB as uad-export and the profiler count them), speed and recorded mAP."""
    name = Path(model).name if model is not None else type(detector).__name__
    size = f", {Path(model).stat().st_size / 1e6:.2f} MB" if model is not None else ""
    line = f"detector: {name}{size}, {1e3 / max(detect_ms, 1e-6):.1f} frames/s"
    recorded = (getattr(detector, "metadata", None) or {}).get("checkpoint_metrics") or {}
    if recorded.get("map50") is not None:
        line += f", mAP50 {recorded['map50']:.3f} / mAP50-95 {recorded.get('map50_95', float('nan')):.3f}"
        line += " (its validation when trained)"
    return line


def _plot(result: FlightResult, path: Path) -> Path | None:
    """The flight's top view, or None without matplotlib (an optional dependency)."""
    from uadlib.sim.flight.plots import plot_flight

    try:
        plot_flight(result, path, title=f"course {result.course.seed}: {result.outcome}")
    except ImportError:
        return None
    return path
