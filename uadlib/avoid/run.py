"""The avoidance run on stereo input: what ``uad-avoid LEFT RIGHT`` does, as two library calls.

:func:`open_stereo_run` opens the input (two images, videos or folders, a live side-by-side stream or two
live sources paired by capture time) and builds the per-frame pipeline, so that a bad input or model fails
before anything is written; :func:`run_stereo` then runs every pair through the pipeline, writes the run
folder (``commands.jsonl``, overlays, ``summary.json``) and returns the run's summary. A notebook calls
the two in turn; the command adds its arguments, the run folder and the report around them.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uadlib.avoid.pipeline import AvoidancePipeline
from uadlib.avoid.settings import AvoidSettings


@dataclass
class StereoRun:
    """An opened stereo input and its pipeline: ``pairs`` yields the frames (``close()`` them when live)."""

    pairs: Iterable[Any]
    pipeline: AvoidancePipeline
    live: bool
    total: int | None  # frames to come, when known
    closed: bool = False

    def close(self) -> None:
        """Close a live input and the pipeline's worker thread (once: the run and its caller may both close it)."""
        if self.live and not self.closed:
            self.pairs.close()  # type: ignore[attr-defined]
        if not self.closed:
            self.pipeline.close()
        self.closed = True


def _required(value: str | None, key: str) -> str:
    if not value:
        raise ValueError(f"avoidance settings: {key} is not set")
    return value


def make_detector(settings: AvoidSettings):
    """The :class:`uadlib.runtime.Detector` of the settings' ``detector`` section (``threads`` None: the
    runtime's default, every core, as the stages run one after the other)."""
    from uadlib.runtime import Detector

    d = settings.detector
    model = _required(d.model, "detector.model")
    # The section's keys are Detector's own arguments, named alike.
    keys = ("conf", "iou", "threads", "backend", "precision", "spinning")
    return Detector(model, **{key: getattr(d, key) for key in keys})


def is_live(settings: AvoidSettings) -> bool:
    """Whether the settings' left source is a camera, stream or pipeline (not files)."""
    from uadlib.runtime.live import is_live_source

    left = settings.camera.left
    return bool(left) and is_live_source(_required(left, "camera.left"))


def open_stereo_run(settings: AvoidSettings, warn: Callable[[str], None] | None = None) -> StereoRun:
    """Open the settings' stereo input and build its pipeline; a bad input, calibration or model raises here.

    A live input must deliver its first pair within ``camera.first_frame_timeout_s``.
    """
    from uadlib.avoid.sources import count_pairs, stereo_pairs
    from uadlib.stereo import load_calibration

    camera = settings.camera
    left, calib = _required(camera.left, "camera.left"), _required(camera.calib, "camera.calib")
    if is_live(settings):
        from uadlib.runtime.live import open_live_stereo

        calibration = load_calibration(calib)
        pairs = open_live_stereo(left, camera.right, tolerance_s=camera.pair_tolerance_s, on_event=warn)
        try:
            pairs.wait_first(camera.first_frame_timeout_s)
            sgbm = settings.sgbm.config(calibration)
            pipeline = AvoidancePipeline(
                make_detector(settings), calibration, settings.planner, sgbm=sgbm, depth=settings.sgbm.depth
            )
        except BaseException:
            pairs.close()
            raise
        return StereoRun(pairs, pipeline, live=True, total=None)
    right = _required(camera.right, "camera.right (files need both sides)")
    files = stereo_pairs(left, right)  # a bad input fails before the model loads
    calibration = load_calibration(calib)
    pipeline = AvoidancePipeline(
        make_detector(settings),
        calibration,
        settings.planner,
        sgbm=settings.sgbm.config(calibration),
        depth=settings.sgbm.depth,
    )
    return StereoRun(files, pipeline, live=False, total=count_pairs(left, right))


def _live_fields(pair: Any) -> dict | None:
    if not hasattr(pair, "capture_time"):
        return None
    return {"seq": pair.seq, "capture_time": pair.capture_time, "skew_s": pair.skew_s}


def run_stereo(
    run: StereoRun,
    save_dir: str | Path,
    *,
    model: str | None = None,
    draw: bool = True,
    video: bool = False,
    max_frames: int | None = None,
    vehicle: Any = None,
    on_record: Callable[[dict], None] | None = None,
    progress: str | None = None,
    warn: Callable[[str], None] | None = None,
) -> dict:
    """Run every pair of ``run`` through its pipeline into the run folder ``save_dir``; returns the summary.

    ``vehicle`` (e.g. a :class:`uadlib.vehicle.MavlinkVehicle`) gets every command through ``send``;
    ``on_record`` sees every frame's record; ``max_frames`` stops early; ``progress`` labels a progress bar
    on stderr (None: none). Unreadable pairs are skipped and said through ``warn``. The records and a
    live input are closed however the loop ends (a Ctrl-C included).
    """
    from tqdm import tqdm

    from uadlib.avoid.record import AvoidRecorder

    recorder = AvoidRecorder(Path(save_dir), draw=draw, video=video)
    start = time.perf_counter()
    try:
        bar = tqdm(run.pairs, total=run.total, desc=progress, unit="frame", disable=progress is None, file=sys.stderr)
        for pair in bar:
            if pair.left is None or pair.right is None:
                recorder.skip(pair.name, pair.problem)
                if warn is not None:
                    warn(f"skipped {pair.name}: {pair.problem}")
                continue
            if pair.fps:
                recorder.fps = pair.fps
            outcome = run.pipeline(pair.left, pair.right)
            if vehicle is not None:
                vehicle.send(outcome.command)
            record = recorder.write(pair.name, outcome, _live_fields(pair))
            if on_record is not None:
                on_record(record)
            if max_frames and recorder.frames >= max_frames:
                break
    finally:
        run.close()
        summary = recorder.close(seconds=round(time.perf_counter() - start, 2), model=str(model))
    return summary
