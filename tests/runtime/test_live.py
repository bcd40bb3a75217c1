"""Live sources against real streams: ffmpeg serves a generated test pattern on the loopback interface.

Every wait is bounded; ports are taken free from the kernel; only 127.0.0.1 is used.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.live import LiveFrame, LiveSource, ReconnectPolicy, is_live_source, open_live_stereo, predict_live
from uadlib.runtime.live.spec import has_gstreamer, parse_live_source
from uadlib.runtime.live.stereo import PairedLiveSources, split_side_by_side
from uadlib.runtime.results import ImageResult, Timing

FFMPEG = shutil.which("ffmpeg")
needs_ffmpeg = pytest.mark.skipif(FFMPEG is None, reason="ffmpeg is not installed (apt-get install -y ffmpeg)")
W, H, FPS = 160, 120, 25
QUICK = ReconnectPolicy(initial_delay_s=0.1, factor=1.5, max_delay_s=0.5, max_attempts=60, max_total_s=15.0)


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """ffmpeg streaming its test pattern (MPEG-2 in MPEG-TS, paced at FPS) to ``url``; TCP URLs listen."""

    def __init__(self, url: str, size: tuple[int, int] = (W, H)):
        self.url, self.size = url, size
        self.proc: subprocess.Popen | None = None

    def start(self) -> Server:
        w, h = self.size
        out = f"{self.url}?listen=1" if self.url.startswith("tcp://") else f"{self.url}?pkt_size=1316"
        cmd = [FFMPEG, "-hide_banner", "-loglevel", "error", "-re", "-f", "lavfi"]
        cmd += ["-i", f"testsrc=size={w}x{h}:rate={FPS}", "-c:v", "mpeg2video", "-g", "5", "-bf", "0"]
        cmd += ["-f", "mpegts", out]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
        return self

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)


class Events:
    """Collects a source's one-line messages; ``wait_for`` waits (bounded) for one containing a text."""

    def __init__(self):
        self.lines: list[str] = []
        self._cond = threading.Condition()

    def __call__(self, line: str) -> None:
        with self._cond:
            self.lines.append(line)
            self._cond.notify_all()

    def wait_for(self, text: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        with self._cond:
            while not any(text in line for line in self.lines):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True


@pytest.fixture
def tcp_server():
    server = Server(f"tcp://127.0.0.1:{free_port()}").start()
    yield server
    server.stop()


def _frames(source: LiveSource, n: int, timeout: float = 10.0) -> list[LiveFrame]:
    out = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        frame = source.read(timeout=max(deadline - time.monotonic(), 0.01))
        if frame is not None:
            out.append(frame)
    return out


# --- what counts as live ---


@pytest.mark.parametrize(
    "text",
    ["0", "3", 0, "rtsp://10.0.0.2/cam", "RTSP://host:554/x", "http://host/stream.mjpg", "https://h/s", "udp://@:5000"]
    + ["tcp://127.0.0.1:9000", "/dev/video0", "videotestsrc ! videoconvert ! appsink"],
)
def test_live_sources_are_recognised(text):
    assert is_live_source(text)


@pytest.mark.parametrize("text", ["image.jpg", "videos/", "data/*.png", "file:///tmp/a.mp4", "ftp://h/a.mp4", "-1"])
def test_files_folders_and_other_schemes_are_not_live(text, tmp_path):
    assert not is_live_source(text)


def test_a_digit_name_of_an_existing_file_is_a_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("7").write_bytes(b"")
    assert not is_live_source("7")
    assert is_live_source("8")


def test_parse_names_cameras_and_masks_credentials():
    assert parse_live_source("2").target == 2 and parse_live_source("2").name == "camera2"
    spec = parse_live_source("rtsp://user:secret@10.1.2.3:554/live/main?tcp")
    assert spec.kind == "stream" and spec.target.startswith("rtsp://user:secret@")
    assert "secret" not in spec.shown and "secret" not in spec.name
    assert spec.name == "rtsp_10_1_2_3_554_live_main"


def test_a_pipeline_without_gstreamer_is_one_line(monkeypatch):
    import uadlib.runtime.live.spec as spec_module

    monkeypatch.setattr(spec_module.cv2, "getBuildInformation", lambda: "  Video I/O:\n    GStreamer:   NO\n")
    assert not has_gstreamer()
    with pytest.raises(RuntimeInputError, match="no GStreamer support") as err:
        parse_live_source("videotestsrc ! appsink")
    assert "\n" not in str(err.value)


def test_a_file_is_refused_as_live_source():
    with pytest.raises(RuntimeInputError, match="not a live source"):
        LiveSource("clip.mp4")


# --- stereo from frames (no stream needed) ---


def test_side_by_side_split_halves():
    image = np.zeros((4, 9, 3), np.uint8)
    image[:, :4] = 10
    image[:, 4:8] = 20
    pair = split_side_by_side(LiveFrame(Path("cam"), image, 5, 30.0, seq=5, capture_time=1.5, capture_monotonic=2.5))
    assert pair.left.shape == pair.right.shape == (4, 4, 3)
    assert (pair.left == 10).all() and (pair.right == 20).all()  # the odd last column is dropped
    assert (pair.name, pair.seq, pair.capture_time, pair.fps) == ("cam_000005", 5, 1.5, 30.0)


class _FakeSource:
    """Stands in for a LiveSource: hands out scripted frames (capture_monotonic in s)."""

    def __init__(self, name: str, times: list[float]):
        self.name = name
        self.spec = parse_live_source("tcp://127.0.0.1:1")
        self._frames = [
            LiveFrame(Path(name), np.full((2, 2), i, np.uint8), i, None, seq=i, capture_monotonic=t)
            for i, t in enumerate(times)
        ]
        self.ended = False

    def drain(self) -> list[LiveFrame]:
        out, self._frames = self._frames, []
        return out

    def add_listener(self, event) -> None:
        pass

    def stats(self) -> dict:
        return {}

    def close(self) -> None:
        self.ended = True


def test_pairing_takes_the_nearest_frames_and_counts_the_unpaired():
    left = _FakeSource("L", [0.00, 0.04, 0.08, 0.30])
    right = _FakeSource("R", [0.005, 0.11, 0.295])
    paired = PairedLiveSources(left, right, tolerance_s=0.01)  # type: ignore[arg-type]
    pair = paired.read(timeout=0.5)
    # (0.00, 0.005) and (0.30, 0.295) are within 10 ms; only the newest is returned
    assert pair is not None and int(pair.left[0, 0]) == 3 and int(pair.right[0, 0]) == 2
    assert pair.skew_s == pytest.approx(-0.005)
    assert paired.stale_pairs == 1
    assert (paired.unpaired_left, paired.unpaired_right) == (2, 1)  # L 0.04, 0.08 and R 0.11 had no partner
    left.ended = True
    assert paired.read(timeout=0.5) is None


def test_a_silent_side_does_not_make_the_other_pile_up():
    left, right = _FakeSource("L", [0.04 * i for i in range(12)]), _FakeSource("R", [])
    paired = PairedLiveSources(left, right, tolerance_s=0.01, backlog=4)  # type: ignore[arg-type]
    assert paired.read(timeout=0.1) is None
    assert (paired.unpaired_left, len(paired._lefts)) == (8, 4)


# --- real streams on 127.0.0.1 ---


def test_an_unreachable_stream_gives_up_within_its_bounds():
    events = Events()
    policy = ReconnectPolicy(initial_delay_s=0.05, max_delay_s=0.1, max_attempts=3, max_total_s=5.0)
    start = time.monotonic()
    with LiveSource(f"tcp://127.0.0.1:{free_port()}", reconnect=policy, open_timeout_s=1, on_event=events) as source:
        with pytest.raises(RuntimeInputError, match="gave up after 3 attempts"):
            source.wait_first(timeout=10)
        assert list(source) == []  # iteration ends cleanly
    assert time.monotonic() - start < 8
    assert len(events.lines) == 1 and "gave up" in events.lines[0]


@needs_ffmpeg
def test_tcp_frames_arrive_stamped_newest_first_and_close_stops_the_thread(tcp_server):
    source = LiveSource(tcp_server.url, reconnect=QUICK, open_timeout_s=3, read_timeout_s=3)
    try:
        source.wait_first(timeout=15)
        frames = _frames(source, 5)
        assert len(frames) == 5
        assert all(f.image is not None and f.image.shape == (H, W, 3) for f in frames)
        seqs = [f.seq for f in frames]
        assert seqs == sorted(seqs) and len(set(seqs)) == 5
        walls, monos = [f.capture_time for f in frames], [f.capture_monotonic for f in frames]
        assert all(b > a for a, b in zip(walls, walls[1:])) and all(b > a for a, b in zip(monos, monos[1:]))
        assert abs(walls[-1] - time.time()) < 5
        assert frames[0].path.name == source.name and frames[0].index == frames[0].seq
        # a slow consumer gets the newest frame, the ones in between are dropped
        before = source.dropped
        time.sleep(0.6)  # about 15 frames at 25 fps
        late = source.read(timeout=5)
        assert late is not None and late.seq >= frames[-1].seq + 8
        assert source.dropped - before >= 7
        assert late.age_s < 0.5  # a backlog would be at least the 0.6 s slept
    finally:
        source.close(timeout=5)
    assert not source.running
    assert source.read(timeout=0.5) is None and list(source) == []


@needs_ffmpeg
def test_a_killed_server_is_reported_and_a_restarted_one_picked_up(tcp_server):
    events = Events()
    with LiveSource(tcp_server.url, reconnect=QUICK, open_timeout_s=2, read_timeout_s=2, on_event=events) as source:
        source.wait_first(timeout=15)
        before = _frames(source, 2)
        assert len(before) == 2
        tcp_server.stop()
        assert events.wait_for("stream dropped, reconnecting", timeout=10), events.lines
        tcp_server.start()
        assert events.wait_for("reconnected", timeout=20), events.lines
        after = _frames(source, 2)
        assert len(after) == 2 and after[0].seq > before[-1].seq
        assert after[0].capture_time > before[-1].capture_time
        assert source.reconnects == 1 and source.running
    assert not source.running
    assert [line for line in events.lines if "\n" in line] == []


@needs_ffmpeg
@pytest.mark.slow
def test_udp_stream_and_two_sources_paired_by_time():
    ports = [free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_DGRAM)]
    servers = [Server(f"udp://127.0.0.1:{p}").start() for p in ports]
    try:
        stereo = open_live_stereo(
            f"udp://127.0.0.1:{ports[0]}", f"udp://127.0.0.1:{ports[1]}", tolerance_s=0.03, reconnect=QUICK
        )
        with stereo:
            stereo.wait_first(timeout=15)
            pairs = []
            deadline = time.monotonic() + 20
            while len(pairs) < 5 and time.monotonic() < deadline:
                pair = stereo.read(timeout=1.0)
                if pair is not None:
                    pairs.append(pair)
            assert len(pairs) == 5
            assert all(p.left.shape == p.right.shape == (H, W, 3) and abs(p.skew_s) <= 0.03 for p in pairs)
            assert [p.seq for p in pairs] == sorted(p.seq for p in pairs)
    finally:
        for s in servers:
            s.stop()


@needs_ffmpeg
def test_a_side_by_side_stream_splits_into_pairs():
    server = Server(f"tcp://127.0.0.1:{free_port()}", size=(2 * W, H)).start()
    try:
        with open_live_stereo(server.url, reconnect=QUICK, open_timeout_s=3, read_timeout_s=3) as stereo:
            stereo.wait_first(timeout=15)
            pair = stereo.read(timeout=5)
            assert pair is not None and pair.left.shape == pair.right.shape == (H, W, 3)
            assert not np.array_equal(pair.left, pair.right)  # the test pattern differs across its width
    finally:
        server.stop()


class _InterruptedDetector:
    """One box per frame; the call after ``frames`` frames raises KeyboardInterrupt (a Ctrl-C mid-run)."""

    def __init__(self, frames: int):
        self.left, self.shapes = frames, []

    def __call__(self, images):
        if self.left == 0:
            raise KeyboardInterrupt
        self.left -= 1
        self.shapes.append(images[0].shape)
        return [ImageResult(np.array([[10, 20, 50, 60, 0.9, 0]]), "detect", ["box"], images[0].shape[:2])]

    def reset_timing(self) -> None:
        pass

    def timing(self) -> Timing:
        return Timing()


@needs_ffmpeg
def test_predict_live_closes_every_record_on_ctrl_c(tcp_server, tmp_path):
    import json

    source = LiveSource(tcp_server.url, reconnect=QUICK, open_timeout_s=3, read_timeout_s=3)
    detector = _InterruptedDetector(frames=3)
    summary, stats = predict_live(detector, source, tmp_path, save_json=True, first_frame_timeout_s=15)
    source.close(timeout=5)
    assert stats["interrupted"] and summary.frames == 3 and summary.detections == 3
    assert detector.shapes == [(H, W, 3)] * 3
    records = json.loads((tmp_path / "predictions.json").read_text())
    assert [r["seq"] for r in records] == sorted(r["seq"] for r in records) and len(records) == 3
    assert all(r["latency_ms"] >= 0 and r["capture_time"] > 0 for r in records)
    assert all(r["frame"] == r["seq"] and r["source"] == source.name for r in records)
    assert len(list((tmp_path / "labels").glob(f"{source.name}_*.txt"))) == 3
    video = tmp_path / f"{source.name}.mp4"
    assert video.is_file() and video.stat().st_size > 0
