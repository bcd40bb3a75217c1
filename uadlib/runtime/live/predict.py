"""``uad-predict`` on a live source: the newest frame, one at a time, through a detector into a run folder.

The outputs are those of :func:`uadlib.runtime.predict.predict_source` for a video (the drawn
``NAME.mp4``, ``labels/NAME_SEQ.txt``, ``predictions.json``), named after the source; each JSON
record also carries the frame's ``seq``, ``capture_time`` and the ``latency_ms`` from grab to result.
Frames are predicted one by one (a batch would wait for frames and add latency). The run ends when
the source is given up, after ``max_frames`` frames or ``duration_s`` seconds, or on Ctrl-C, and in
every case the outputs are closed and the JSON written.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from uadlib.runtime.base import DetectorBase
from uadlib.runtime.live.reader import LiveSource
from uadlib.runtime.predict import PredictSummary, _Outputs
from uadlib.runtime.writers import write_json


def _annotate(record: dict, frame, done: float) -> None:
    record.update(
        seq=frame.seq,
        capture_time=round(frame.capture_time, 6),
        latency_ms=round((done - frame.capture_monotonic) * 1e3, 2),
    )


def predict_live(
    detector: DetectorBase,
    source: LiveSource | str | int,
    save_dir: str | Path,
    save_txt: bool = True,
    save_conf: bool = False,
    save_json: bool = False,
    draw: bool = True,
    max_frames: int | None = None,
    duration_s: float | None = None,
    first_frame_timeout_s: float = 10.0,
    warn: Callable[[str], None] | None = None,
) -> tuple[PredictSummary, dict]:
    """Predict on the live ``source`` (a :class:`LiveSource`, or what opens one) into the existing ``save_dir``.

    Returns the summary and the source's :meth:`~LiveSource.stats` (plus ``interrupted``: whether Ctrl-C
    ended it). Raises :class:`~uadlib.runtime.RuntimeInputError` when no frame comes within
    ``first_frame_timeout_s``. A source given as text is opened here (its messages go to ``warn``) and closed.
    """
    owned = not isinstance(source, LiveSource)
    live = source if isinstance(source, LiveSource) else LiveSource(source, on_event=warn)
    save_dir = Path(save_dir)
    summary = PredictSummary(save_dir)
    outputs = _Outputs(save_dir, draw, save_txt, save_conf, save_json)
    interrupted = False
    detector.reset_timing()
    start = time.perf_counter()
    try:
        live.wait_first(first_frame_timeout_s)
        end = None if duration_s is None else time.monotonic() + duration_s
        for frame in live:
            result = detector([frame.image])[0]
            outputs.add(frame, result)
            if outputs.records is not None:
                _annotate(outputs.records[-1], frame, time.monotonic())
            summary.frames += 1
            summary.detections += len(result)
            if max_frames is not None and summary.frames >= max_frames:
                break
            if end is not None and time.monotonic() > end:
                break
    except KeyboardInterrupt:
        interrupted = True  # the normal end of a live run: close everything below and report
    finally:
        outputs.close()
        if owned:
            live.close()
    summary.seconds = time.perf_counter() - start
    summary.timing = detector.timing()
    if outputs.records is not None:
        summary.json_path = write_json(save_dir / "predictions.json", outputs.records)
    return summary, {**live.stats(), "interrupted": interrupted}
