"""The action-decision tracker on an exported network: runs through onnxruntime, needs no torch at import."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest

from uadlib.track.actions import ACTIONS
from uadlib.track.adnet_eval import evaluate, summarize, track_sequence
from uadlib.track.state import TrackState


@dataclass
class Seq:
    frames: np.ndarray
    boxes: np.ndarray
    distances: np.ndarray


def _moving_square(n: int = 8) -> Seq:
    rng = np.random.default_rng(0)
    frames = np.repeat(rng.integers(0, 60, (1, 72, 96, 3)).astype(np.uint8), n, 0)
    boxes = np.zeros((n, 4), np.float32)
    for k in range(n):
        x, y = 20 + 3 * k, 20 + k
        frames[k, y : y + 18, x : x + 24] = 220
        boxes[k] = [x, y, x + 24, y + 18]
    boxes[3] = np.nan  # target out of view on one frame
    return Seq(frames, boxes, np.linspace(2, 9, n).astype(np.float32))


@pytest.fixture(scope="module")
def tiny_onnx(tmp_path_factory):
    torch = pytest.importorskip("torch")
    from uadlib.export.action import export_action_net
    from uadlib.models.action_net import ActionNet, ActionNetConfig

    torch.manual_seed(0)
    net = ActionNet(ActionNetConfig(patch_size=64, channels=(8, 8, 8), fc=16, history=3)).eval()
    path, _ = export_action_net(net, tmp_path_factory.mktemp("adnet") / "tiny.onnx", alpha=0.03, context=1.5)
    return path


def test_the_tracker_module_imports_without_torch():
    code = (
        "import sys; sys.modules['torch'] = None\n"  # any torch import now raises ImportError
        "import uadlib.track.adnet, uadlib.track.adnet_eval, uadlib.track.actions\n"
        "assert 'torch' not in {m for m in sys.modules if sys.modules[m] is not None}\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_tracker_follows_the_interface_and_bounds_its_actions(tiny_onnx):
    from uadlib.track.adnet import ActionTracker, ActionTrackerConfig

    seq = _moving_square()
    tracker = ActionTracker(tiny_onnx, ActionTrackerConfig(max_actions=5, candidates=16))
    assert tracker.net.patch_size == 64 and tracker.net.history == 3 and tracker.net.alpha == 0.03
    tracker.reset(seq.boxes[0])
    states = [tracker.update(f) for f in seq.frames[1:]]
    assert all(isinstance(s, TrackState) and s.xyxy is not None for s in states)
    assert [s.frame_index for s in states] == list(range(len(states)))
    assert all(0 <= a <= 5 for a in tracker.actions_per_frame) and len(tracker.actions_per_frame) == len(states)
    assert 0 <= tracker.mean_actions_per_frame <= 5
    for s in states:  # boxes stay inside the frame (centre) and at least 4 px wide
        cx, w = (s.xyxy[0] + s.xyxy[2]) / 2, s.xyxy[2] - s.xyxy[0]
        assert 0 <= cx <= 96 and w >= 4 - 1e-4 and 0 <= s.conf <= 1
    # the same frames again give the same boxes (the candidate sampler is seeded)
    tracker.reset(seq.boxes[0])
    again = [tracker.update(f) for f in seq.frames[1:]]
    np.testing.assert_array_equal(np.stack([s.xyxy for s in again]), np.stack([s.xyxy for s in states]))


def test_a_tracker_without_a_box_reports_lost(tiny_onnx):
    from uadlib.track.adnet import ActionTracker

    tracker = ActionTracker(tiny_onnx)
    tracker.reset()
    state = tracker.update(np.zeros((40, 40, 3), np.uint8))
    assert state.lost and state.xyxy is None
    tracker = ActionTracker(tiny_onnx, detector=lambda frame: (np.array([5, 5, 20, 20]), 0.9))
    tracker.reset()
    assert tracker.update(np.zeros((40, 40, 3), np.uint8)).xyxy is not None


def test_a_foreign_onnx_file_is_refused(tmp_path):
    from uadlib.track.adnet import ActionTracker

    bad = tmp_path / "x.onnx"
    bad.write_bytes(b"not onnx")
    with pytest.raises(ValueError, match="not a readable ONNX file"):
        ActionTracker(bad)


class _Oracle:
    """A stand-in tracker that returns the truth shifted by a fixed offset (known IoU per frame)."""

    def __init__(self, seq, shift):
        self.seq, self.shift, self.t = seq, shift, 0
        self.actions_per_frame: list[int] = []

    def reset(self, box_xyxy=None):
        self.t = 0

    def update(self, frame):
        self.t += 1
        self.actions_per_frame.append(2)
        box = self.seq.boxes[self.t]
        if not np.all(np.isfinite(box)):
            return TrackState(None, 0.0, True)
        return TrackState(box + [self.shift, 0, self.shift, 0], 0.9, self.t == 7)


def test_metrics_by_hand():
    seq = _moving_square()
    rec = track_sequence(_Oracle(seq, 6.0), seq)  # 24 px wide box shifted 6 px: IoU 18 / 30 = 0.6
    assert rec["scored"].sum() == 6  # 8 frames, the first starts the track, one has no target
    np.testing.assert_allclose(rec["iou"][rec["scored"]], 0.6, atol=1e-6)
    table = summarize([rec])
    assert table["all"]["success50"] == 1 and table["all"]["success70"] == 0
    assert table["all"]["recall"] == pytest.approx(5 / 6)  # frame 7 is reported lost
    assert table["all"]["actions_per_frame"] == 2
    near, far = table["near"]["frames"], table["far"]["frames"]
    assert near + far == 6 and near == int(np.sum(rec["scored"] & (seq.distances <= 5)))
    assert evaluate(_Oracle(seq, 0.0), [seq])["all"]["mean_iou"] == pytest.approx(1.0)


def test_action_names_are_recorded_in_the_file(tiny_onnx):
    from uadlib.track.adnet import ActionNetSession

    assert ActionNetSession(tiny_onnx).meta["actions"] == list(ACTIONS)
