"""The torch-free part of ``uad-predict``: frames of a source through a detector into a run folder.

Writes, into ``save_dir``: the annotated images (same file names) and videos (``NAME.mp4``),
``labels/NAME.txt`` per image (``labels/NAME_FRAME.txt`` per video frame) and, if asked,
``predictions.json``. Frames that cannot be read are skipped, reported through ``warn`` and
counted. Any detector with the runtime's call interface works (the onnxruntime
:class:`~uadlib.runtime.Detector` or the torch :class:`~uadlib.models.predictor.TorchDetector`).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from uadlib.runtime.base import DetectorBase
from uadlib.runtime.draw import draw_result
from uadlib.runtime.frames_out import open_video
from uadlib.runtime.results import ImageResult, Timing
from uadlib.runtime.sources import Frame, count_frames, is_video, iter_frames, resolve_source
from uadlib.runtime.writers import prediction_record, write_bytes, write_json, write_labels

_WRITABLE = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")


@dataclass
class PredictSummary:
    """What a prediction run did: frames predicted, skipped ones, detections, time, where it wrote."""

    save_dir: Path
    frames: int = 0
    detections: int = 0
    skipped: list[str] = field(default_factory=list)
    seconds: float = 0.0
    timing: Timing = field(default_factory=Timing)
    json_path: Path | None = None

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    def __str__(self) -> str:
        skipped = f", {len(self.skipped)} skipped" if self.skipped else ""
        return (
            f"{self.frames} images{skipped}, {self.detections} detections in {self.seconds:.1f} s "
            f"({self.fps:.1f} images/s); {self.timing}"
        )


class _Outputs:
    """The run folder's writers: drawn images and videos, label files, JSON records."""

    def __init__(self, save_dir: Path, draw: bool, save_txt: bool, save_conf: bool, save_json: bool):
        self.save_dir, self.draw, self.save_txt, self.save_conf = save_dir, draw, save_txt, save_conf
        self.records: list[dict] | None = [] if save_json else None
        self._stems: dict[Path, str] = {}
        self._video: tuple[Path, cv2.VideoWriter] | None = None

    def _stem(self, path: Path) -> str:
        """A unique output stem per source file (``a``, ``a_2`` when two sources share a name)."""
        if path not in self._stems:
            used, stem, n = set(self._stems.values()), path.stem, 2
            while stem in used:
                stem, n = f"{path.stem}_{n}", n + 1
            self._stems[path] = stem
        return self._stems[path]

    def _video_writer(self, frame: Frame) -> cv2.VideoWriter:
        if self._video is None or self._video[0] != frame.path:
            self.close()
            h, w = _image(frame).shape[:2]
            out = self.save_dir / f"{self._stem(frame.path)}.mp4"
            writer, _ = open_video(out, frame.fps or 30.0, (w, h))
            self._video = (frame.path, writer)
        return self._video[1]

    def add(self, frame: Frame, result: ImageResult) -> None:
        stem = self._stem(frame.path)
        video = frame.index is not None
        if self.draw:
            drawn = draw_result(_image(frame), result)
            if video:
                self._video_writer(frame).write(drawn)
            else:
                suffix = frame.path.suffix.lower() if frame.path.suffix.lower() in _WRITABLE else ".jpg"
                ok, data = cv2.imencode(suffix, drawn)
                if ok:  # cv2.imwrite would fail silently on a full disk: written here, a failure is named
                    write_bytes(self.save_dir / f"{stem}{suffix}", data.tobytes())
        if self.save_txt:
            name = f"{stem}_{frame.index}.txt" if video else f"{stem}.txt"
            write_labels(self.save_dir / "labels" / name, result, self.save_conf)
        if self.records is not None:
            self.records.append(prediction_record(frame.path, frame.index, result))

    def close(self) -> None:
        if self._video is not None:
            self._video[1].release()
            self._video = None


def _image(frame: Frame) -> np.ndarray:
    """The frame's image; frames that could not be read are skipped before they reach the outputs."""
    if frame.image is None:
        raise ValueError(f"{frame.path}: no image to write ({frame.problem or 'not read'})")
    return frame.image


def _batches(frames: Iterable[Frame], size: int, on_skip: Callable[[Frame], None]):
    batch: list[Frame] = []
    for frame in frames:
        if frame.image is None:
            on_skip(frame)
            continue
        batch.append(frame)
        if len(batch) == size:
            yield batch
            batch = []
    if batch:
        yield batch


def predict_source(
    detector: DetectorBase,
    source: str | Path,
    save_dir: str | Path,
    save_txt: bool = True,
    save_conf: bool = False,
    save_json: bool = False,
    draw: bool = True,
    progress: bool = False,
    warn: Callable[[str], None] | None = None,
) -> PredictSummary:
    """Predict on every frame of ``source`` and write the outputs into the existing ``save_dir``.

    Raises :class:`~uadlib.runtime.RuntimeInputError` when ``source`` names no image or video;
    unreadable files are skipped (``warn`` gets one line each, default :func:`warnings.warn`).
    """
    files = resolve_source(source)
    save_dir = Path(save_dir)
    summary = PredictSummary(save_dir)
    outputs = _Outputs(save_dir, draw, save_txt, save_conf, save_json)
    warn = warn or (lambda msg: warnings.warn(msg, stacklevel=3))
    from tqdm import tqdm

    bar = tqdm(total=count_frames(files), unit="img", disable=not progress, dynamic_ncols=True)

    def skip(frame: Frame) -> None:
        summary.skipped.append(str(frame.path))
        warn(f"{frame.path}: {frame.problem}, skipped")
        bar.update(1)

    detector.reset_timing()
    start = time.perf_counter()
    try:
        for batch in _batches(iter_frames(files), detector.chunk_size, skip):
            for frame, result in zip(batch, detector([f.image for f in batch])):
                outputs.add(frame, result)
                summary.detections += len(result)
            summary.frames += len(batch)
            bar.update(len(batch))
    finally:
        outputs.close()
        bar.close()
    summary.seconds = time.perf_counter() - start
    summary.timing = detector.timing()
    if outputs.records is not None:
        summary.json_path = write_json(save_dir / "predictions.json", outputs.records)
    return summary


__all__ = ["PredictSummary", "is_video", "predict_source"]
