"""What ``uad-avoid`` writes for a run: one JSON command per frame, overlay images or a video, a summary.

Layout of the run folder::

    commands.jsonl      one line per frame: {"frame": name, "command": {...}, "detections": [...], "timings_ms": {...}}
    overlays/NAME.jpg   the decision drawn on the rectified left image (or overlay.mp4 with ``video=True``)
    summary.json        frames, commands per action, mean milliseconds per stage, frames per second
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

from uadlib.avoid.overlay import detection_distances, draw_decision
from uadlib.avoid.pipeline import STAGES, FrameOutcome
from uadlib.core.files import write_json
from uadlib.runtime.frames_out import FrameSink


def _detection_record(det: Any, distance: float) -> dict:
    record = det.to_dict() if hasattr(det, "to_dict") else {"name": det.name, "xyxy": [float(v) for v in det.xyxy]}
    record["distance_m"] = round(distance, 3) if math.isfinite(distance) else None
    return record


def frame_record(name: str, outcome: FrameOutcome) -> dict:
    """The JSON-ready record of one frame (NaN written as null)."""
    distances = detection_distances(outcome.command, len(outcome.detections))
    return {
        "frame": name,
        "command": outcome.command.to_dict(),
        "detections": [_detection_record(d, float(r)) for d, r in zip(outcome.detections, distances)],
        "timings_ms": {k: round(v, 2) for k, v in outcome.timings.items()},
    }


class AvoidRecorder:
    """Writes a run's frames into ``save_dir`` and keeps the totals for its summary."""

    def __init__(self, save_dir: str | Path, draw: bool = True, video: bool = False, fps: float = 5.0):
        self.save_dir = Path(save_dir)
        self.save_dir.mkdir(parents=True, exist_ok=True)
        self.draw, self.video, self.fps = draw, video, fps
        self.actions: Counter[str] = Counter()
        self.stage_ms = dict.fromkeys(STAGES, 0.0)
        self.frame_ms = 0.0  # wall time per frame: less than the stages' sum when depth and detection overlap
        self.frames = 0
        self.skipped: list[str] = []
        self._jsonl = (self.save_dir / "commands.jsonl").open("w", encoding="utf-8")
        self._frames = FrameSink(self.save_dir / "overlays", self.save_dir / "overlay.mp4" if video else None, fps)

    def skip(self, name: str, problem: str) -> None:
        self.skipped.append(f"{name}: {problem}")

    def write(self, name: str, outcome: FrameOutcome, extra: dict | None = None) -> dict:
        """Record one frame (``extra``: more fields for its record, e.g. a live frame's capture time);
        returns its JSON record."""
        record = {**frame_record(name, outcome), **(extra or {})}
        self._jsonl.write(json.dumps(record) + "\n")
        self._jsonl.flush()
        self.frames += 1
        self.actions[outcome.command.action] += 1
        for k in STAGES:
            self.stage_ms[k] += outcome.timings.get(k, 0.0)
        self.frame_ms += outcome.total_ms
        if self.draw:
            self._frames.write(name, draw_decision(outcome.left, outcome.detections, outcome.command))
        return record

    @property
    def overlay_path(self) -> Path | None:
        return self._frames.path

    def summary(self, **extra: Any) -> dict:
        """Frames, skipped inputs, commands per action, mean ms per stage and the pipeline's frames per second."""
        n = max(self.frames, 1)
        mean = {k: round(v / n, 2) for k, v in self.stage_ms.items()}
        total = sum(mean.values())
        frame = self.frame_ms / n
        return {
            "frames": self.frames,
            "skipped": list(self.skipped),
            "actions": dict(self.actions),
            "mean_ms": {**mean, "total": round(total, 2), "frame": round(frame, 2)},
            "pipeline_fps": round(1e3 / frame, 2) if frame > 0 else None,
            **extra,
        }

    def close(self, **extra: Any) -> dict:
        """Finish the files; writes and returns the summary."""
        self._jsonl.close()
        self._frames.close()
        summary = self.summary(**extra)
        write_json(self.save_dir / "summary.json", summary)
        return summary
