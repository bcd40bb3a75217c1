"""One stereo frame in, one flight command out: rectify, SGBM depth, detect, range, decide (paper 000, Fig. 5).

The pipeline is what ``uad-avoid`` runs on every frame, from files or in the simulator's closed loop,
so both report the same stage timings. The detector is any callable that takes a BGR uint8 image and
returns its detections (``uadlib.runtime.Detector`` for an exported model); it runs on the rectified
left image, so its boxes and the depth map share one pixel grid.

Depth and detection need only the rectified pair, not each other, so with ``overlap=True`` SGBM runs on
a worker thread while the detector runs on the calling one (OpenCV's matcher and onnxruntime both release
the GIL). Both stages compute exactly what they compute one after the other, so the command is the same
either way. The default runs them in turn: on a quiet two-core machine the overlap was measured slower
(docs/avoid.md), faster only while other jobs loaded the cores.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from uadlib.avoid.planner import AvoidanceConfig, AvoidancePlanner, Command
from uadlib.runtime.errors import RuntimeInputError
from uadlib.stereo.calibration import StereoCalibration
from uadlib.stereo.disparity import SGBMConfig, compute_disparity, depth_from_disparity
from uadlib.stereo.partial import partial_disparity
from uadlib.stereo.rectification import rectification_maps, rectify_pair

STAGES = ("rectify", "sgbm", "detect", "plan")
DEPTH_MODES = ("full", "regions")


@dataclass(frozen=True)
class FrameOutcome:
    """What the pipeline made of one stereo frame.

    Attributes:
        command: the decision of Algorithm 1 (with the per-detection distances of Algorithm 2).
        detections: the detector's output on ``left``.
        left: the rectified left image (what was detected on and what overlays are drawn on).
        depth: (H, W) metres, NaN where SGBM found no match.
        timings: milliseconds per stage, keys ``STAGES`` (each stage's own duration; with depth and
            detection overlapped, the two durations overlap in time).
        wall_ms: milliseconds from the pair's arrival to the command; None: the sum of ``timings``.
    """

    command: Command
    detections: Sequence
    left: np.ndarray
    depth: np.ndarray
    timings: dict[str, float] = field(default_factory=dict)
    wall_ms: float | None = None

    @property
    def total_ms(self) -> float:
        """The frame's time: ``wall_ms`` when measured, otherwise the stages one after the other."""
        return float(self.wall_ms if self.wall_ms is not None else sum(self.timings.values()))


def ranging_penalties(channels: int) -> tuple[int, int]:
    """SGBM's smoothness penalties for ranging, P1 = 8·cn and P2 = 32·cn (why: :func:`default_sgbm`)."""
    return 8 * channels, 32 * channels


def default_sgbm(
    calibration: StereoCalibration, nearest_m: float = 1.0, channels: int = 3, grey: bool = False
) -> SGBMConfig:
    """SGBM settings for ranging: a disparity range that reaches ``nearest_m`` (f·B/Z rounded up to a
    multiple of 16), smoothness penalties P1 = 8·cn, P2 = 32·cn, and no matches in textureless blocks;
    ``grey`` matches the grey images (``cn`` is then 1, whatever ``channels`` says).

    OpenCV's usual penalties (8·cn·b², 32·cn·b²) snap smooth surfaces to whole-pixel disparities, up to
    0.25 px off, which alone costs 3-4 % of range at 8-10 m with a 0.12 m baseline; the smaller ones
    keep the sub-pixel disparity within 1/16 px on the textured surfaces measured in docs/avoid.md.
    SGBM also matches a clear sky, arbitrarily and often near, which keeps the planner slowing and
    hovering under open sky (docs/flight.md); blocks with a mean horizontal gradient under 0.5 grey
    levels per pixel are left unmatched.
    """
    d_max = calibration.focal_px * calibration.baseline / max(nearest_m, 1e-3)
    p1, p2 = ranging_penalties(1 if grey else channels)
    return SGBMConfig(
        num_disparities=int(np.ceil((d_max + 1) / 16.0) * 16),
        block_size=5,
        p1=p1,
        p2=p2,
        min_texture=0.5,
        grey=grey,
    )


def stereo_depth(left: np.ndarray, right: np.ndarray, calibration: StereoCalibration, sgbm: SGBMConfig) -> np.ndarray:
    """Depth (H, W) metres of a rectified pair, NaN where SGBM found no match: the pipeline's depth stage."""
    disparity = compute_disparity(left, right, sgbm)
    return depth_from_disparity(disparity, calibration.focal_px, calibration.baseline)


def region_depth(
    left: np.ndarray,
    right: np.ndarray,
    calibration: StereoCalibration,
    sgbm: SGBMConfig,
    regions: Sequence[Sequence[float]],
) -> np.ndarray:
    """:func:`stereo_depth` inside ``regions`` only (pixel boxes), NaN elsewhere (uadlib.stereo.partial)."""
    disparity = partial_disparity(left, right, regions, sgbm)
    return depth_from_disparity(disparity, calibration.focal_px, calibration.baseline)


def _is_ideal(calibration: StereoCalibration) -> bool:
    """True when the images are already rectified (no distortion, no rotation): remapping would be a no-op."""
    return (
        not np.any(calibration.D1)
        and not np.any(calibration.D2)
        and np.allclose(calibration.R1, np.eye(3))
        and np.allclose(calibration.R2, np.eye(3))
        and np.allclose(calibration.K1, calibration.P1[:, :3])
        and np.allclose(calibration.K2, calibration.P2[:, :3])
    )


class AvoidancePipeline:
    """Rectify -> SGBM depth and detection (side by side with ``overlap``) -> Algorithms 2 and 1, with per-stage
    timings.

    Args:
        detector: callable ``image (H, W, 3) uint8 BGR -> list of detections`` (objects with ``xyxy``
            and ``name``), e.g. :class:`uadlib.runtime.Detector`.
        calibration: the stereo rig; its rectified left camera (``P1``) is the planner's camera.
        config: the planner's thresholds and sizes.
        sgbm: SGBM settings (default: :func:`default_sgbm`, range down to 1 m).
        overlap: run SGBM on a worker thread while the detector runs; False (the default) runs the stages
            one after the other on the calling thread. The outcome is the same; only the wall time differs:
            on a quiet 2-core machine overlapping was no faster (0.94-0.97x; faster, 1.15x, only while
            other jobs loaded the machine: docs/avoid.md), so it is an option, not the default.
        depth: "full" (the default) matches the whole frame; "regions" detects first and matches only
            where the planner reads depth (:meth:`AvoidancePlanner.depth_regions`: the centre region and
            the pixels Algorithm 2 samples in each box), NaN elsewhere; robust mode's "avoid" and a
            "hover_rotate" that starts a hover are then decided again on the whole frame's depth, so
            those frames carry the full map and the full-frame decision (and the frame after an avoid
            starts with the whole frame); a hover that goes on reads no depth beyond the regions. Not
            with ``overlap`` (the regions need the detections).
    """

    def __init__(
        self,
        detector: Callable[[np.ndarray], Sequence],
        calibration: StereoCalibration,
        config: AvoidanceConfig | None = None,
        sgbm: SGBMConfig | None = None,
        overlap: bool = False,
        depth: str = "full",
    ):
        if depth not in DEPTH_MODES:
            raise ValueError(f"AvoidancePipeline: depth must be one of {', '.join(DEPTH_MODES)}, got {depth!r}")
        if overlap and depth == "regions":
            raise ValueError("AvoidancePipeline: depth='regions' needs the detections first; it cannot overlap them")
        self.detector = detector
        self.calibration = calibration
        self.planner = AvoidancePlanner(calibration, config or AvoidanceConfig())
        self.sgbm = sgbm or default_sgbm(calibration)
        self.overlap = overlap
        self.depth_mode = depth
        self._last_action: str | None = None  # depth="regions": the previous frame's command
        self._maps = None if _is_ideal(calibration) else rectification_maps(calibration)
        self._worker: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()

    def __call__(self, left: np.ndarray, right: np.ndarray) -> FrameOutcome:
        w, h = self.calibration.image_size
        for name, image in (("left", left), ("right", right)):
            if image.shape[:2] != (h, w):
                raise RuntimeInputError(
                    f"{name} image is {image.shape[1]}x{image.shape[0]} but the calibration is for {w}x{h} images"
                )
        timings: dict[str, float] = {}
        start = time.perf_counter()
        if self._maps is not None:
            left, right = rectify_pair(left, right, self._maps)
        timings["rectify"], t = _lap(start)
        if self.depth_mode == "regions":
            return self._in_regions(left, right, timings, t)
        if self.overlap:
            depth, detections = self._overlapped(left, right, timings)
            t = time.perf_counter()
        else:
            depth = stereo_depth(left, right, self.calibration, self.sgbm)
            timings["sgbm"], t = _lap(t)
            detections = self.detector(left)
            timings["detect"], t = _lap(t)
        command = self.planner.step(detections, depth)
        timings["plan"], end = _lap(t)
        wall = (end - start) * 1e3 if self.overlap else None
        return FrameOutcome(command, detections, left, depth, timings, wall)

    def _in_regions(self, left: np.ndarray, right: np.ndarray, timings: dict[str, float], t: float) -> FrameOutcome:
        """Detect, match the regions the planner reads, plan; the whole frame again for the commands that
        read beyond them. Each stage's time sums its passes."""
        detections = self.detector(left)
        timings["detect"], t = _lap(t)
        timings["sgbm"] = timings["plan"] = 0.0
        # Avoids come in runs (a leg is replanned for several frames): after one, the next frame starts
        # with the whole frame rather than matching its regions first.
        after_avoid = self._last_action == "avoid" and self._reads_whole_frame("avoid")
        passes = ("whole",) if after_avoid else ("regions", "whole")
        for which in passes:
            if which == "whole":
                depth = stereo_depth(left, right, self.calibration, self.sgbm)
            else:
                regions = self.planner.depth_regions(detections, left.shape[:2])
                depth = region_depth(left, right, self.calibration, self.sgbm, regions)
            sgbm_ms, t = _lap(t)
            command = self.planner.step(detections, depth)
            plan_ms, t = _lap(t)
            timings["sgbm"] += sgbm_ms
            timings["plan"] += plan_ms
            if not self._reads_whole_frame(command.action):
                break
        self._last_action = command.action
        return FrameOutcome(command, detections, left, depth, timings)

    def _reads_whole_frame(self, action: str) -> bool:
        """Whether a command decided on the regions' depth must be decided again on the whole frame's.

        Robust mode's avoid reads the near depths of the whole frame for its safe area (paper mode's
        reads only the boxes). A hover that starts takes its turn direction from the whole view (the
        simulator's free side); a hover that goes on reads no depth, and a hover decided on the regions
        is the whole frame's decision too: fewer depths mark fewer cells occupied, so where the regions
        leave no free area the whole frame leaves none, and the rest of the decision reads the regions.
        """
        if action == "avoid":
            return self.planner.config.mode != "paper"
        return action == "hover_rotate" and self._last_action != "hover_rotate"

    def _overlapped(
        self, left: np.ndarray, right: np.ndarray, timings: dict[str, float]
    ) -> tuple[np.ndarray, Sequence]:
        """Depth on the worker thread, detections on this one; each stage timed in its own thread."""
        future = self._submit(left, right)
        t = time.perf_counter()
        try:
            detections = self.detector(left)
        finally:
            timings["detect"], _ = _lap(t)
            # However the detector ends, the worker's frame is finished before the next one starts;
            # a detector's error is the one raised, not the depth's.
            wait([future])
        depth, timings["sgbm"] = future.result()
        return depth, detections

    def _submit(self, left: np.ndarray, right: np.ndarray) -> Future:
        with self._lock:  # one worker per pipeline, made on the first frame
            if self._worker is None:
                self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="uad-sgbm")
        return self._worker.submit(self._timed_depth, left, right)

    def _timed_depth(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, float]:
        t = time.perf_counter()
        depth = stereo_depth(left, right, self.calibration, self.sgbm)
        return depth, (time.perf_counter() - t) * 1e3

    def close(self) -> None:
        """Stop the worker thread (a later frame starts a new one)."""
        with self._lock:
            worker, self._worker = self._worker, None
        if worker is not None:
            worker.shutdown(wait=True)


def _lap(start: float) -> tuple[float, float]:
    now = time.perf_counter()
    return (now - start) * 1e3, now
