"""benchmarks/track_sap.py's pure parts: sizes, methods, the interleaved run and the speed-accuracy table."""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from uadlib.track.state import TrackState

PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "track_sap.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("track_sap_bench", PATH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop(spec.name, None)


@dataclass
class Seq:
    frames: np.ndarray
    boxes: np.ndarray
    distances: np.ndarray

    def __len__(self) -> int:
        return len(self.frames)


class EchoTracker:
    """Answers the true box on the frames listed in ``hits``, lost elsewhere; logs its calls in ``log``."""

    def __init__(self, name, truth, hits, log):
        self.name, self.truth, self.hits, self.log = name, truth, set(hits), log
        self.t, self.last_detected = -1, False

    def reset(self, box=None):
        self.t = -1

    def update(self, frame):
        self.t += 1
        self.log.append(self.name)
        self.last_detected = self.t in self.hits
        box = self.truth[self.t] if self.last_detected else None
        return TrackState(box, 1.0 if box is not None else 0.0, box is None, None, self.t)


def _seq(n=4):
    boxes = np.array([[10, 10, 30, 30]] * n, np.float32)
    boxes[1] = np.nan  # out of view
    return Seq(np.zeros((n, 8, 8, 3), np.uint8), boxes, np.array([2.0, 3.0, 8.0, 9.0][:n], np.float32))


def test_sizes_and_methods(bench):
    assert bench.parse_size("native", (640, 480)) == (480, 640)
    assert bench.parse_size("320", (640, 480)) == (320, 320)
    assert bench.parse_size("480x640", (640, 480)) == (480, 640)
    with pytest.raises(ValueError, match="detector input size"):
        bench.parse_size("big", (640, 480))
    methods = bench.methods_for(["320", "native", "480x640"], ["320"], (640, 480))
    assert [m.name for m in methods] == ["full frame 320", "full frame 640x480", "SAP 320"]  # repeats dropped


def test_interleaved_run_rotates_the_order_and_the_table_shows_each_method(bench):
    seq, log = _seq(), []
    trackers = {
        "a": EchoTracker("a", seq.boxes, hits={0, 2, 3}, log=log),
        "b": EchoTracker("b", seq.boxes, hits={0}, log=log),
    }
    records = bench.track_interleaved(trackers, [seq])
    assert log == ["a", "b", "b", "a", "a", "b", "b", "a"]  # frame by frame, the order rotating
    assert records["a"][0]["seconds"] >= 0 and records["a"][0]["cpu"] >= 0
    results = {name: bench.measures(recs, [seq]) for name, recs in records.items()}
    # visible frames: 0 (2 m) and 2, 3 (8, 9 m); "a" finds all three, "b" only the near one
    assert results["a"][bench.FAR]["recall"] == 1.0 and results["b"][bench.FAR]["recall"] == 0.0
    assert results["b"][bench.NEAR]["recall"] == 1.0 and results["b"][bench.NEAR]["frames"] == 1
    table = bench.speed_accuracy_table(results, {"a": "320x320"}).splitlines()
    assert len(table) == 4 and "CPU ms / frame" in table[0]
    assert table[2].startswith("| a | 320x320 | 1.000 | 1.000 | 1.000 | 1.000 |")
    assert table[3].startswith("| b |  | 0.000 | 0.000 | 1.000 | 1.000 |")
