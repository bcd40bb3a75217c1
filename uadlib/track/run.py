"""A tracking run (what ``uad-track`` does): frames in, a tracker and the visual servo per frame, a run folder out.

:func:`track_video` opens a video, an image, a folder of images or a glob pattern, builds the
tracker that :class:`TrackOptions` asks for (``sap``: the search-area-proposal tracker, ``full``: the
same detector on whole frames, ``adnet``: the action-decision tracker on an exported network),
runs every frame's box through the visual servo (Eqs. 4-7) and writes the run folder of
:mod:`uadlib.track.record`: ``tracks.csv``, ``track.mp4`` (or ``frames/*.jpg``) and ``summary.json``.
A notebook calls it as the command does::

    from uadlib.track.run import TrackOptions, track_video

    run = track_video("flight.mp4", TrackOptions(model="det.onnx"), project="runs/track")
    run.summary["lost"], run.save_dir

Deployment side: numpy, OpenCV and onnxruntime only.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uadlib.core.files import atomic_write
from uadlib.runtime.writers import named_errors
from uadlib.track.state import Tracker

METHODS = ("sap", "full", "adnet")

Box = tuple[float, float, float, float]


class TrackerUnavailable(RuntimeError):
    """A part of uadlib the chosen method needs is not installed (the message says which)."""


@dataclass(frozen=True)
class TrackOptions:
    """What a tracking run uses.

    Attributes:
        model: ONNX detector (``sap``, ``full``) or exported action network (``adnet``).
        method: ``"sap"``, ``"full"`` or ``"adnet"``.
        detector: ``adnet`` only: ONNX detector that finds the target in the first frame.
        init_box: the target in the first frame, x1 y1 x2 y2 pixels (``adnet`` needs it or ``detector``).
        reference_size: the servo's reference size sqrt(w h) px (None: the first box's).
        conf: detection confidence threshold.
        iou: NMS IoU threshold.
        threads: onnxruntime intra-op threads of the detector (None: onnxruntime's choice).
        backend, precision: the detector's engine and precision (:class:`uadlib.runtime.Detector`'s).
        margin: ``sap``: crop side / box side.
        min_crop: ``sap``: smallest crop side, px.
        lost_after: ``sap``: misses before the track is lost.
        video: write the annotated frames as ``track.mp4`` (False: ``frames/*.jpg``).
        draw: write annotated frames at all.
        sap: every setting of the ``sap``/``full`` trackers (None: the defaults with ``conf``, ``margin``,
            ``min_crop`` and ``lost_after`` above); when given, those four fields are not used for it.
        servo: the visual servo's settings (None: the defaults); ``dt`` follows the source's frame rate.
        max_frames: stop after this many tracked frames (None: at the end of the source).
        first_frame_timeout_s: a live source that delivers no frame within this time is an error.
    """

    model: str | os.PathLike
    method: str = "sap"
    detector: str | os.PathLike | None = None
    init_box: Box | None = None
    reference_size: float | None = None
    conf: float = 0.25
    iou: float = 0.7
    threads: int | None = None
    backend: str = "auto"
    precision: str = "auto"
    margin: float = 4.0
    min_crop: float = 160.0
    lost_after: int = 5
    video: bool = True
    draw: bool = True
    sap: Any = None  # SearchAreaConfig (kept loose so that this module imports no tracker)
    servo: Any = None  # ServoConfig
    max_frames: int | None = None
    first_frame_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"TrackOptions: method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.detector and self.method != "adnet":
            raise ValueError("TrackOptions: detector applies to method adnet only (sap and full use model)")
        if self.method == "adnet" and not (self.detector or self.init_box):
            raise ValueError("TrackOptions: method adnet needs init_box or detector for the first box")


@dataclass(frozen=True)
class TrackRun:
    """The outcome of :func:`track_video`: the run folder, its summary (as in ``summary.json``) and
    whether this run created the folder (so a caller may remove it when no frame could be used)."""

    save_dir: Path
    summary: dict[str, Any]
    created: bool


def _detector(path, options: TrackOptions):
    from uadlib.runtime import Detector

    return Detector(
        path,
        conf=options.conf,
        iou=options.iou,
        threads=options.threads,
        backend=options.backend,
        precision=options.precision,
    )


def _first_box(detector) -> Callable[[np.ndarray], tuple[np.ndarray | None, float]]:
    """The action tracker's start: the detector's most confident box in a frame (None when it finds none)."""

    def initial(frame: np.ndarray) -> tuple[np.ndarray | None, float]:
        result = detector(frame)
        if not len(result):
            return None, 0.0
        best = int(result.conf.argmax())
        return result.xyxy[best], float(result.conf[best])

    return initial


def open_tracker(options: TrackOptions) -> Tracker:
    """The tracker ``options`` asks for; a missing or unloadable model, or one of the wrong kind, raises
    ``RuntimeInputError``, a missing part of uadlib :class:`TrackerUnavailable`."""
    from uadlib.track.sap import FullFrameTracker, SearchAreaConfig, SearchAreaTracker

    if options.method == "adnet":
        try:
            from uadlib.track.adnet import ActionTracker
        except ImportError as e:
            raise TrackerUnavailable(f"the action-decision tracker is not available ({e})") from None
        initial = _first_box(_detector(options.detector, options)) if options.detector else None
        return ActionTracker(options.model, detector=initial)
    if options.sap is not None:
        config = options.sap
    else:
        config = SearchAreaConfig(
            conf=options.conf, margin=options.margin, min_crop=options.min_crop, lost_after=options.lost_after
        )
        config = dataclasses.replace(config, redetect_conf=max(config.redetect_conf, options.conf))
    cls = SearchAreaTracker if options.method == "sap" else FullFrameTracker
    return cls(_detector(options.model, options), config)


def _warn_stderr(message: str) -> None:
    from tqdm import tqdm

    tqdm.write(f"warning: {message}", file=sys.stderr)  # through tqdm: a progress bar stays intact


def _frame_name(frame) -> str:
    return frame.path.stem if frame.index is None else f"{frame.path.stem}_{frame.index:06d}"


def _frames_of(source: Sequence[Path] | Iterable[Any]) -> tuple[Iterable[Any], int | None]:
    """Frames and their count: files from ``resolve_source`` are read here, anything else is taken as
    an iterable of frames (a live source) of unknown length."""
    from uadlib.runtime.sources import count_frames, iter_frames

    if isinstance(source, Sequence) and all(isinstance(f, Path) for f in source):
        return iter_frames(source), count_frames(source)
    return source, None


def track_frames(
    files: Sequence[Path] | Iterable[Any],
    tracker: Tracker,
    options: TrackOptions,
    save_dir: str | os.PathLike,
    progress: str | None = None,
    warn: Callable[[str], None] | None = None,
    vehicle: Any = None,
) -> dict[str, Any]:
    """Track the frames of ``files`` (from :func:`uadlib.runtime.sources.resolve_source`, or any iterable
    of :class:`~uadlib.runtime.sources.Frame` such as a live source) into ``save_dir``.

    Unreadable frames are skipped, each named through ``warn`` (default: a warning line on stderr);
    ``progress`` labels a progress bar on stderr (None: no bar); ``vehicle`` (e.g. a
    :class:`uadlib.vehicle.MavlinkVehicle`) gets every servo command through ``send``. The records are
    closed however the loop ends (a Ctrl-C included). Returns the run's summary.
    """
    from tqdm import tqdm

    from uadlib.track.controls import make_controller
    from uadlib.track.draw import draw_track
    from uadlib.track.record import TrackRecorder
    from uadlib.track.servo import ServoConfig

    warn = warn or _warn_stderr
    tracker.reset(options.init_box)
    servo = make_controller(tracker, options.servo or ServoConfig(), options.reference_size)
    if options.init_box and options.reference_size is None:
        servo.reset(options.init_box)
    recorder = TrackRecorder(Path(save_dir), draw=options.draw, video=options.video)
    frames, total = _frames_of(files)
    bar = tqdm(frames, total=total, desc=progress, unit="frame", disable=progress is None, file=sys.stderr)
    try:
        for frame in bar:
            name = _frame_name(frame)
            if frame.image is None:
                recorder.skip(name, frame.problem)
                where = frame.path.name if frame.index is None else f"{frame.path.name} frame {frame.index}"
                warn(f"skipped {where}: {frame.problem}")
                continue
            if options.init_box is not None and recorder.frames == 0:
                check_init_box(options.init_box, frame.image.shape[1], frame.image.shape[0])
            if frame.fps and recorder.frames == 0:
                recorder.fps = frame.fps
                servo.config = dataclasses.replace(servo.config, dt=1.0 / frame.fps)
            t0 = time.perf_counter()
            state = tracker.update(frame.image)
            command = servo(None if state.lost else state.xyxy, (frame.image.shape[1], frame.image.shape[0]))
            if vehicle is not None:
                vehicle.send(command)
            ms = (time.perf_counter() - t0) * 1e3
            image = draw_track(frame.image, tracker, state, command) if options.draw else None
            recorder.write(
                name, str(frame.path), frame.index, state, command, ms, image, getattr(frame, "capture_time", None)
            )
            if options.max_frames and recorder.frames >= options.max_frames:
                break
    finally:
        summary = recorder.close(method=options.method, model=str(options.model), reference_size=servo.reference_size)
    return summary


def track_video(
    source: str | os.PathLike,
    options: TrackOptions,
    project: str | os.PathLike = "runs/track",
    name: str = "exp",
    exist_ok: bool = False,
    progress: str | None = None,
    warn: Callable[[str], None] | None = None,
    vehicle: Any = None,
    config_yaml: str | None = None,
) -> TrackRun:
    """Track ``source`` (a video, an image, a folder of images, a glob pattern, or a live source: a camera
    index, a stream URL, a GStreamer pipeline; docs/live.md) into ``project/name`` (``exp2``, ``exp3`` ...
    when taken, unless ``exist_ok``).

    A bad source fails before the model loads (a live source that gives no first frame within
    ``options.first_frame_timeout_s`` too), and a bad model before the run folder is made:
    ``RuntimeInputError`` or ``FileNotFoundError`` (one-line messages), :class:`TrackerUnavailable`.
    ``progress``, ``warn`` and ``vehicle`` are as for :func:`track_frames`; ``config_yaml``, when given, is
    written to the run folder as ``config.yaml`` (the run's settings).

    ``project`` is checked first (:class:`uadlib.core.files.OutputPathError`: a file in the way, a folder
    that takes no files, a full disk). The run folder is this run's alone while it runs
    (:class:`uadlib.core.files.RunFolder`: a second run on it raises ``RunDirLocked`` naming the owner's
    pid), and a run that raises (an interrupt aside) takes the folder it created away again. An
    ``options.init_box`` outside the first frame raises ``RuntimeInputError``.
    """
    from uadlib.core.files import RunFolder, check_output_folder, check_run_name
    from uadlib.runtime.live import LiveSource, is_live_source

    check_run_name(name)
    check_output_folder(project, "--project")  # before any work: a run cannot fail at its first write
    text = os.fspath(source)
    live = LiveSource(text, on_event=warn or _warn_stderr) if is_live_source(text) else None
    try:
        if live is not None:
            live.wait_first(options.first_frame_timeout_s)
            frames: Sequence[Path] | Iterable[Any] = live
        else:
            from uadlib.runtime.sources import resolve_source

            frames = resolve_source(text)
        tracker = open_tracker(options)
        # the run folder is this run's (its lock) until the run ends; a failed run takes it away again
        with RunFolder(project, name, exist_ok=exist_ok) as folder, named_errors(folder.path):
            if config_yaml is not None:
                with atomic_write(folder.path / "config.yaml", "w", encoding="utf-8", fsync=False) as f:
                    f.write(config_yaml)
            summary = track_frames(frames, tracker, options, folder.path, progress, warn, vehicle)
    finally:
        if live is not None:
            live.close()
    return TrackRun(folder.path, summary, folder.created)


def check_init_box(box: Box, width: int, height: int) -> None:
    """The first box must cover part of the first frame (``width`` x ``height``): a box outside it, or one
    without area, gives a tracker nothing to follow. Raises ``RuntimeInputError``."""
    from uadlib.runtime import RuntimeInputError

    x1, y1, x2, y2 = box
    inside_w = min(x2, width) - max(x1, 0.0)
    inside_h = min(y2, height) - max(y1, 0.0)
    if not (inside_w > 0 and inside_h > 0):
        raise RuntimeInputError(
            f"--init-box {x1:g},{y1:g},{x2:g},{y2:g} is outside the first frame ({width}x{height} px) "
            "or has no area: give X1,Y1,X2,Y2 pixels inside it"
        )
