"""The tracking run as a library call: frames in, a tracker and the servo per frame, the run folder out."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.sources import resolve_source
from uadlib.track.run import TrackOptions, TrackRun, track_frames, track_video
from uadlib.track.state import TrackState


class Drifting:
    """A stand-in tracker: a box that moves 4 px right per frame, lost on the frames listed."""

    def __init__(self, lost_on=()):
        self.lost_on = set(lost_on)
        self.started_at = None
        self.box = None

    def reset(self, box_xyxy=None) -> None:
        self.started_at = box_xyxy
        self.box = np.asarray(box_xyxy, np.float32)

    def update(self, frame: np.ndarray) -> TrackState:
        self.box = self.box + np.array([4, 0, 4, 0], np.float32)
        k = int(self.box[0])
        if k in self.lost_on:
            return TrackState(None, 0.0, True)
        return TrackState(self.box.copy(), 0.9, False)


@pytest.fixture
def folder(tmp_path):
    root = tmp_path / "frames"
    root.mkdir()
    for i in range(3):
        cv2.imwrite(str(root / f"{i:06d}.png"), np.full((72, 96, 3), 60 + 40 * i, np.uint8))
    (root / "000003.png").write_bytes(b"not a picture")
    return root


def _rows(run_dir):
    with (run_dir / "tracks.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_track_frames_writes_a_row_per_frame_and_names_what_it_skipped(folder, tmp_path):
    box = (20.0, 20.0, 40.0, 36.0)
    options = TrackOptions(model="stand-in", init_box=box, video=False)
    tracker, warnings = Drifting(lost_on={28}), []
    summary = track_frames(resolve_source(folder), tracker, options, tmp_path / "run", warn=warnings.append)
    assert tracker.started_at == box  # the run starts the tracker at the given box
    rows = _rows(tmp_path / "run")
    assert [r["x1"] for r in rows] == ["24.00", "", "32.00"]  # the second frame lost, so no box
    assert [r["lost"] for r in rows] == ["0", "1", "0"]
    assert len(warnings) == 1 and "000003.png" in warnings[0] and warnings[0].startswith("skipped ")
    assert summary["frames"] == 3 and summary["lost"] == 1 and len(summary["skipped"]) == 1
    assert summary == json.loads((tmp_path / "run" / "summary.json").read_text())
    assert sorted(p.name for p in (tmp_path / "run" / "frames").iterdir()) == [
        "000000.jpg",
        "000001.jpg",
        "000002.jpg",
    ]


def test_track_frames_without_drawing_writes_no_frames(folder, tmp_path):
    options = TrackOptions(model="stand-in", init_box=(20, 20, 40, 36), draw=False)
    track_frames(resolve_source(folder), Drifting(), options, tmp_path / "run", warn=lambda m: None)
    assert not (tmp_path / "run" / "frames").exists() and not list((tmp_path / "run").glob("track.*"))
    assert len(_rows(tmp_path / "run")) == 3


def test_track_video_checks_the_source_before_the_model(tmp_path):
    with pytest.raises(RuntimeInputError, match="no such file or folder"):
        track_video(tmp_path / "missing", TrackOptions(model=tmp_path / "missing.onnx"), project=tmp_path)
    assert list(tmp_path.iterdir()) == []  # no run folder made for nothing


def test_track_video_increments_the_run_folder(folder, tmp_path, monkeypatch):
    import uadlib.track.run as run_module

    monkeypatch.setattr(run_module, "open_tracker", lambda options: Drifting())
    options = TrackOptions(model="stand-in", init_box=(20, 20, 40, 36), draw=False)
    first = track_video(folder, options, project=tmp_path, name="r", warn=lambda m: None)
    second = track_video(folder, options, project=tmp_path, name="r", warn=lambda m: None)
    again = track_video(folder, options, project=tmp_path, name="r", exist_ok=True, warn=lambda m: None)
    assert isinstance(first, TrackRun) and first.created and second.created and not again.created
    assert (first.save_dir.name, second.save_dir.name, again.save_dir.name) == ("r", "r2", "r")
    assert first.summary["frames"] == 3 and first.summary["method"] == "sap"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"method": "kcf"}, "method must be one of"),
        ({"detector": "det.onnx"}, "detector applies to method adnet only"),
        ({"method": "adnet"}, "needs init_box or detector"),
    ],
)
def test_track_options_reject_what_cannot_run(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TrackOptions(model="m.onnx", **kwargs)


def test_the_run_module_imports_without_torch():
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "import uadlib.track.run, uadlib.track\n"
        "from uadlib.track import track_video, SearchAreaTracker, ActionTracker\n"
        "assert 'torch' not in [m for m, v in sys.modules.items() if v is not None]\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_action_set_loads_alone():
    """The training side reads uadlib.track.actions: importing it loads no other module of the package."""
    code = "import sys, uadlib.track.actions; print(sorted(m for m in sys.modules if m.startswith('uadlib')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == str(["uadlib", "uadlib.track", "uadlib.track.actions"])
