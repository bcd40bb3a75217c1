"""What ``uad-track`` writes for a run: a per-frame CSV of boxes and commands, the annotated frames
(or a video) and a summary.

Layout of the run folder::

    tracks.csv        one row per frame: frame, source, index, box x1 y1 x2 y2, conf, lost, crop x1 y1
                      x2 y2, the servo's action, vx vy vz yaw_rate, its errors eu ev es, milliseconds,
                      and the frame's capture time (Unix seconds; live sources only, else empty)
    track.mp4         the annotated frames (or frames/NAME.jpg with ``video=False``)
    summary.json      frames, frames lost, commands per action, mean ms per frame, frames per second
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from pathlib import Path
from typing import Any

from uadlib.core.files import write_json
from uadlib.runtime.frames_out import FrameSink
from uadlib.track.servo import Command
from uadlib.track.state import TrackState

COLUMNS = (
    "frame", "source", "index", "x1", "y1", "x2", "y2", "conf", "lost", "crop_x1", "crop_y1", "crop_x2",
    "crop_y2", "action", "vx", "vy", "vz", "yaw_rate", "eu", "ev", "es", "ms", "capture_time",
)  # fmt: skip


def _cells(values, n: int = 4) -> list[str]:
    return [""] * n if values is None else [f"{float(v):.2f}" for v in values]


def track_row(
    name: str, source: str, index, state: TrackState, command: Command, ms: float, capture_time: float | None = None
) -> list[str]:
    """One CSV row (empty cells where there is no box, no crop or no capture time)."""
    return [
        name,
        source,
        "" if index is None else str(index),
        *_cells(state.xyxy),
        f"{state.conf:.4f}",
        str(int(state.lost)),
        *_cells(state.crop),
        command.action,
        *(f"{v:.4f}" for v in command.velocity()),
        *(f"{v:.4f}" for v in command.errors),
        f"{ms:.2f}",
        "" if capture_time is None else f"{capture_time:.6f}",
    ]


class TrackRecorder:
    """Writes a tracking run into ``save_dir`` and keeps the totals for its summary."""

    def __init__(self, save_dir: str | Path, draw: bool = True, video: bool = True, fps: float = 30.0):
        self.save_dir = Path(save_dir)
        self.save_dir.mkdir(parents=True, exist_ok=True)
        self.draw, self.video, self.fps = draw, video, fps
        self.frames = self.lost = 0
        self.total_ms = 0.0
        self.actions: Counter[str] = Counter()
        self.skipped: list[str] = []
        self._csv_file = (self.save_dir / "tracks.csv").open("w", newline="", encoding="utf-8")
        self._csv = csv.writer(self._csv_file)
        self._csv.writerow(COLUMNS)
        self._frames = FrameSink(self.save_dir / "frames", self.save_dir / "track.mp4" if video else None, fps)

    def skip(self, name: str, problem: str) -> None:
        self.skipped.append(f"{name}: {problem}")

    def write(
        self,
        name: str,
        source: str,
        index,
        state: TrackState,
        command: Command,
        ms: float,
        image=None,
        capture_time: float | None = None,
    ):
        """Record one frame (``image``: its annotated picture, drawn when the recorder draws; ``capture_time``:
        when a live source grabbed it)."""
        self._csv.writerow(track_row(name, source, index, state, command, ms, capture_time))
        self.frames += 1
        self.lost += int(state.lost)
        self.total_ms += ms
        self.actions[command.action] += 1
        if self.draw and image is not None:
            self._frames.write(name, image)

    @property
    def overlay_path(self) -> Path | None:
        return self._frames.path

    def summary(self, **extra: Any) -> dict:
        n = max(self.frames, 1)
        ms = self.total_ms / n
        return {
            "frames": self.frames,
            "lost": self.lost,
            "skipped": list(self.skipped),
            "actions": dict(self.actions),
            "mean_ms": round(ms, 2),
            "fps": round(1e3 / ms, 2) if ms > 0 and math.isfinite(ms) else None,
            "overlay": None if self.overlay_path is None else str(self.overlay_path),
            **extra,
        }

    def close(self, **extra: Any) -> dict:
        """Finish the files; writes and returns the summary."""
        self._csv_file.close()
        self._frames.close()
        summary = self.summary(**extra)
        write_json(self.save_dir / "summary.json", summary)
        return summary
