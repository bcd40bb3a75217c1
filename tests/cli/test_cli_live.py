"""uad-predict, uad-avoid and uad-track on a real stream: ffmpeg serves a rendered stereo scene (left | right
side by side, MPEG-2 in MPEG-TS) over TCP on 127.0.0.1; with ``--mavlink`` a pymavlink peer on 127.0.0.1
plays the vehicle and receives the setpoints.

Every wait is bounded; the commands stop by themselves (``--max-frames``).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import cv2
import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.export import detector_metadata, export_onnx
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.stereo import save_calibration
from uadlib.worlds.obstacles import Pose, StereoRig, pole, render_stereo

FFMPEG = shutil.which("ffmpeg")
pytestmark = pytest.mark.skipif(FFMPEG is None, reason="ffmpeg is not installed (apt-get install -y ffmpeg)")
RIG = StereoRig().scaled(160, 120)
SETPOINT = "SET_POSITION_TARGET_LOCAL_NED"


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A tiny untrained detector: what it finds does not matter, only that the commands run it."""
    torch.manual_seed(0)
    net = build_model("yolov8n.yaml", nc=2).eval()
    net.names = ["pole", "drone"]
    path = tmp_path_factory.mktemp("live_model") / "det.onnx"
    return export_onnx(net, torch.zeros(1, 3, 64, 128), path, metadata=detector_metadata(net, (64, 128)))


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """Side-by-side stereo frames of a pole coming closer (PNG sequence) and the rig's calibration."""
    root = tmp_path_factory.mktemp("live_scene")
    for i in range(8):
        frame = render_stereo([pole(0.2, 6.0 - 0.3 * i, radius=0.2)], RIG, Pose(), seed=i)
        cv2.imwrite(str(root / f"f{i:03d}.png"), np.hstack([frame.left, frame.right]))
    save_calibration(rig_calibration(RIG), root / "calib.yaml")
    return root


@pytest.fixture
def stream(scene):
    """``tcp://127.0.0.1:PORT``: ffmpeg looping the scene at 20 frames/s, waiting for the reader to connect."""
    url = f"tcp://127.0.0.1:{free_port()}"
    cmd = [FFMPEG, "-hide_banner", "-loglevel", "error", "-re", "-stream_loop", "-1", "-framerate", "20"]
    cmd += ["-i", str(scene / "f%03d.png"), "-c:v", "mpeg2video", "-q:v", "2", "-g", "5", "-bf", "0"]
    cmd += ["-pix_fmt", "yuv420p", "-f", "mpegts", f"{url}?listen=1"]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    time.sleep(0.3)  # the server is listening before the command connects (the reader retries anyway)
    yield url
    proc.kill()
    proc.wait(timeout=10)


class Peer:
    """The vehicle (pymavlink, system 1): heartbeats at 10 Hz, collects what it receives."""

    def __init__(self, mavutil):
        self.mavutil = mavutil
        self.port = free_port(socket.SOCK_DGRAM)
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}", source_system=1, source_component=1)
        self.messages: list = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        mav = self.mavutil.mavlink
        next_beat = 0.0
        while not self._stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.02)
            if msg is not None and msg.get_type() != "BAD_DATA":
                self.messages.append(msg)
            if time.monotonic() >= next_beat:
                self.conn.mav.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0)
                next_beat = time.monotonic() + 0.1

    def setpoints(self) -> list:
        return [m for m in list(self.messages) if m.get_type() == SETPOINT]

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.conn.close()


@pytest.fixture
def peer():
    mavutil = pytest.importorskip("pymavlink.mavutil", reason="pymavlink is not installed")
    p = Peer(mavutil)
    yield p
    p.close()


def test_predict_reads_the_stream_and_records_capture_times(model, stream, tmp_path, capsys):
    from uadlib.cli.predict import main

    before = time.time()
    rc = main([stream, "--model", str(model), "--max-frames", "3", "--save-json", "--threads", "1", "--quiet",
               "--project", str(tmp_path), "--name", "p"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0, out
    records = json.loads((tmp_path / "p" / "predictions.json").read_text())
    assert len(records) == 3
    seqs = [r["seq"] for r in records]
    assert seqs == sorted(seqs) and len(set(seqs)) == 3
    assert all(before - 1 < r["capture_time"] < time.time() for r in records)
    assert len(list((tmp_path / "p" / "labels").glob("*.txt"))) <= 3


def _setpoint_checks(peer: Peer) -> None:
    deadline = time.monotonic() + 3
    while not peer.setpoints() and time.monotonic() < deadline:
        time.sleep(0.02)
    setpoints = peer.setpoints()
    assert setpoints, [m.get_type() for m in peer.messages]
    assert all(m.coordinate_frame == 8 and m.type_mask == 1479 for m in setpoints)  # body NED, velocity + yaw rate
    assert any(m.get_type() == "HEARTBEAT" and m.type == 18 for m in peer.messages)  # an onboard controller


def test_avoid_flies_a_side_by_side_stream_and_sends_setpoints(model, scene, stream, peer, tmp_path, capsys):
    from uadlib.cli.avoid import main

    rc = main([stream, "--model", str(model), "--calib", str(scene / "calib.yaml"), "--max-frames", "3",
               "--mavlink", f"udpout:127.0.0.1:{peer.port}", "--threads", "1", "--no-draw", "--quiet",
               "--project", str(tmp_path), "--name", "a"])  # fmt: skip
    out = capsys.readouterr()
    assert rc == 0, out.err
    run = tmp_path / "a"
    records = [json.loads(line) for line in (run / "commands.jsonl").read_text().splitlines()]
    assert len(records) == 3
    assert all(r["command"]["action"] in ("continue", "slow", "avoid", "hover_rotate") for r in records)
    assert all(r["seq"] >= 1 and r["skew_s"] == 0 and abs(r["capture_time"] - time.time()) < 60 for r in records)
    assert json.loads((run / "summary.json").read_text())["frames"] == 3
    assert "vehicle:" in (run / "config.yaml").read_text()
    _setpoint_checks(peer)

    # the last setpoint the command sent on closing is a hover (the peer's thread may still be reading it)
    def hovering() -> bool:
        last = peer.setpoints()[-1]
        return (last.vx, last.vy, last.vz, last.yaw_rate) == (0, 0, 0, 0)

    deadline = time.monotonic() + 3
    while not hovering() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert hovering(), [(m.vx, m.vy, m.vz, m.yaw_rate) for m in peer.setpoints()[-3:]]


def test_track_follows_a_stream_and_sends_setpoints(model, stream, peer, tmp_path, capsys):
    from uadlib.cli.track import main

    rc = main(["--model", str(model), "--video", stream, "--method", "full", "--max-frames", "3", "--no-draw",
               "--mavlink", f"udpout:127.0.0.1:{peer.port}", "--threads", "1", "--quiet",
               "--project", str(tmp_path), "--name", "t"])  # fmt: skip
    out = capsys.readouterr()
    assert rc == 0, out.err
    run = tmp_path / "t"
    with (run / "tracks.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3
    assert all(abs(float(r["capture_time"]) - time.time()) < 60 for r in rows)  # each frame's grab time
    assert json.loads((run / "summary.json").read_text())["frames"] == 3
    assert (run / "config.yaml").is_file()
    _setpoint_checks(peer)


@pytest.mark.slow
def test_ctrl_c_closes_the_records_and_exits_130(model, scene, stream, tmp_path):
    """SIGINT while uad-avoid reads the stream: one line, exit 130, every record written is whole."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "uadlib.cli.avoid", stream, "--model", str(model), "--calib"]
    cmd += [str(scene / "calib.yaml"), "--no-draw", "--threads", "1", "--project", str(tmp_path), "--name", "c"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        first = proc.stdout.readline()  # the first command's JSON line: the loop is running
        assert first.startswith("{"), proc.stderr.read()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and sum("interrupted" in line for line in err.splitlines()) == 1, err
    run = tmp_path / "c"
    records = [json.loads(line) for line in (run / "commands.jsonl").read_text().splitlines()]
    assert records and json.loads((run / "summary.json").read_text())["frames"] == len(records)
