"""Ctrl-C in every long-running command: exit status 130, one line on stderr and no traceback (from the
command, its arm processes or its DataLoader workers), records that still parse, and state files that
say "interrupted".

Each command runs as a subprocess in its own session; Ctrl-C is SIGINT to the whole process group, as a
terminal sends it (``uad-ablate --jobs 2`` is also interrupted in its parent alone, as ``kill -INT``
does). Tiny models and data, 64 px; each test waits for the first record, then interrupts.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from uadlib.engine.action.checkpoint import read_action_checkpoint
from uadlib.models.checkpoint import read_checkpoint

pytestmark = pytest.mark.slow  # each starts a Python with torch, trains or runs a model, and waits for it

TINY_SCALE = {"scales": {"t": [0.33, 0.0625, 1024]}, "scale": "t"}


def interrupt(
    args: list[str], ready: Callable[[], bool], tmp_path: Path, group: bool = True, limit_s: float = 240.0
) -> tuple[int, str, str]:
    """Run ``python -m ARGS`` until ``ready()``, send SIGINT (to the process group: a terminal's Ctrl-C),
    wait for the end; (exit status, stdout, stderr)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore", "MPLBACKEND": "Agg"}
    out, err = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
    with open(out, "w") as out_file, open(err, "w") as err_file:
        proc = subprocess.Popen(
            [sys.executable, "-m", *args],
            stdout=out_file,
            stderr=err_file,
            env=env,
            cwd=tmp_path,
            start_new_session=True,
        )
        try:
            t0 = time.monotonic()
            while not ready():
                if proc.poll() is not None:
                    pytest.fail(f"ended (exit {proc.returncode}) before it could be interrupted: {err.read_text()}")
                if time.monotonic() - t0 > limit_s:
                    pytest.fail(f"not ready after {limit_s} s: {err.read_text()}")
                time.sleep(0.2)
            if group:
                os.killpg(proc.pid, signal.SIGINT)
            else:
                proc.send_signal(signal.SIGINT)
            rc = proc.wait(timeout=120)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    return rc, out.read_text(), err.read_text()


def assert_one_interrupt_line(rc: int, err: str, prog: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 130, (rc, err)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: interrupted"), err
    return lines[0]


def csv_rows(path: Path) -> list[dict]:
    """Every row of a CSV file, each with every column filled in (a half-written row has too few)."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert all(None not in r and None not in r.values() for r in rows), path
    return rows


def has_file(path: Path) -> Callable[[], bool]:
    return lambda: path.is_file()


# -- training ----------------------------------------------------------------------------------------------------


def test_uad_train(tmp_path, tiny_yaml, uad_1cls):
    run = tmp_path / "runs" / "r"
    args = ["uadlib.cli.train", f"model={tiny_yaml}", f"data={uad_1cls}", "imgsz=64", "epochs=500", "batch=2"]
    args += ["nbs=2", "workers=1", f"project={tmp_path / 'runs'}", "name=r", "progress=false", "plots=false"]
    args += ["val=false", "warmup_epochs=0", "close_mosaic=0"]  # workers=1: a DataLoader worker gets Ctrl-C too
    rc, _, err = interrupt(args, has_file(run / "weights" / "last.pt"), tmp_path)
    assert f"--resume {run} " in assert_one_interrupt_line(rc, err, "uad-train")  # names this run's folder
    epoch = int(read_checkpoint(run / "weights" / "last.pt")["epoch"])  # the last complete epoch, whole
    assert len(csv_rows(run / "results.csv")) in (epoch + 1, epoch + 2)  # + the epoch whose save was cut short
    assert not list((run / "weights").glob(".*.tmp"))


def test_uad_track_train(tmp_path):
    from uadlib.worlds.pursuit.sequences import PursuitSequence, write_sequence

    frames = np.full((6, 60, 80, 3), 60, np.uint8)
    boxes = np.array([[20 + 2 * k, 20, 40 + 2 * k, 36] for k in range(6)], np.float32)
    for k, (x1, y1, x2, y2) in enumerate(boxes.astype(int)):
        frames[k, y1:y2, x1:x2] = 230
    write_sequence(PursuitSequence(frames, boxes, np.linspace(3, 8, 6).astype(np.float32), "s"), tmp_path / "d" / "s")
    config = tmp_path / "tiny.yaml"
    net = {"patch_size": 64, "channels": [8, 8, 8], "fc": 16, "history": 3}
    spec = {"net": net, "batches": 1, "batch_frames": 2, "per_frame": 8, "epochs": 100000, "episodes": 0}
    config.write_text(yaml.safe_dump(spec))
    run = tmp_path / "runs" / "exp"
    args = ["uadlib.cli.track_train", str(config), "--data", str(tmp_path / "d"), "--sequences", "1"]
    args += ["--no-export", "--eval-sequences", "0", "--project", str(tmp_path / "runs"), "--threads", "1", "--quiet"]
    rc, _, err = interrupt(args, has_file(run / "weights" / "last.pt"), tmp_path)
    assert "--resume" in assert_one_interrupt_line(rc, err, "uad-track-train")
    state = read_action_checkpoint(run / "weights" / "last.pt")["train_state"]
    assert state["stage"] == "sl" and len(csv_rows(run / "results.csv")) >= state["epoch"]


def ablate_recipe(tmp_path: Path, data: Path, arms: int) -> Path:
    train = {"data": str(data), "imgsz": 64, "epochs": 500, "batch": 2, "nbs": 2, "workers": 0}
    train.update(warmup_epochs=0, close_mosaic=0, val=False, **TINY_SCALE)
    spec = {
        "name": "micro",
        "train": train,
        "seeds": [0],
        "profile": {"gflops_imgsz": 64, "latency_imgsz": 64, "runs": 1, "warmup": 1},
        "arms": [{"name": f"arm{i}", "model": "yolov8n.yaml"} for i in range(arms)],
    }
    path = tmp_path / "micro.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.mark.parametrize(("jobs", "group"), [(1, True), (2, True), (2, False)], ids=["jobs1", "jobs2", "jobs2-parent"])
def test_uad_ablate(tmp_path, uad_1cls, jobs, group, capsys):
    recipe = ablate_recipe(tmp_path, uad_1cls, jobs)
    results = tmp_path / "runs" / "micro"
    lasts = [results / "arms" / f"arm{i}" / "seed0" / "weights" / "last.pt" for i in range(jobs)]
    args = ["uadlib.cli.ablate", str(recipe), "--project", str(tmp_path / "runs"), "--jobs", str(jobs)]
    rc, _, err = interrupt(args + ["--threads", str(jobs)], lambda: all(p.is_file() for p in lasts), tmp_path, group)
    assert "again to resume" in assert_one_interrupt_line(rc, err, "uad-ablate")
    for i in range(jobs):
        arm = results / "arms" / f"arm{i}"
        assert json.loads((arm / "status.json").read_text())["state"] == "interrupted"
        if jobs > 1:  # the arm process said nothing but its one line either
            log = (arm / "log.txt").read_text()
            assert "Traceback" not in log and log.rstrip().endswith("interrupted"), log
        read_checkpoint(arm / "seed0" / "weights" / "last.pt")
    from uadlib.cli.ablate import main as ablate_main

    assert ablate_main([str(recipe), "--project", str(tmp_path / "runs"), "--report"]) == 0
    capsys.readouterr()
    table = csv_rows(results / "table.csv")
    assert [r["status"] for r in table] == ["interrupted"] * jobs


# -- deployment commands -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def detector(tmp_path_factory) -> Path:
    from uadlib import build_model
    from uadlib.export import detector_metadata, export_onnx

    torch.manual_seed(0)
    net = build_model("yolov8n.yaml", nc=1).eval()
    net.names = ["drone"]
    path = tmp_path_factory.mktemp("det") / "det.onnx"
    return export_onnx(net, torch.zeros(1, 3, 64, 64), path, metadata=detector_metadata(net, (64, 64)))


def _frame(i: int) -> np.ndarray:
    img = np.full((64, 64, 3), 120, np.uint8)
    k = i % 20
    img[16 + k : 28 + k, 20 + k : 36 + k] = (40, 40, 200)
    return img


def test_uad_predict_on_a_folder_of_many_images(tmp_path, detector):
    images = tmp_path / "images"
    images.mkdir()
    for i in range(1500):
        cv2.imwrite(str(images / f"{i:05d}.png"), _frame(i))
    run = tmp_path / "runs" / "exp"
    args = ["uadlib.cli.predict", str(images), "--model", str(detector), "--imgsz", "64", "--batch", "1"]
    args += ["--save-txt", "--save-json", "--threads", "1", "--project", str(tmp_path / "runs"), "--quiet"]

    def predicting() -> bool:  # a few annotated images (and label files) written
        return run.is_dir() and sum(p.is_file() for p in run.rglob("*")) >= 4

    rc, _, err = interrupt(args, predicting, tmp_path)
    assert_one_interrupt_line(rc, err, "uad-predict")
    for path in run.rglob("*.json"):  # whatever was written is whole
        json.loads(path.read_text())


def test_uad_avoid_sim(tmp_path):
    run = tmp_path / "runs" / "exp"
    commands = run / "commands.jsonl"

    def flying() -> bool:
        return commands.is_file() and commands.read_text().count("\n") >= 3

    args = ["uadlib.cli.avoid", "--sim", "--truth", "--project", str(tmp_path / "runs"), "--quiet", "--no-draw"]
    rc, _, err = interrupt(args, flying, tmp_path)
    assert_one_interrupt_line(rc, err, "uad-avoid")
    assert all(json.loads(line) for line in commands.read_text().splitlines())  # every line whole
    for path in run.glob("*.json"):
        json.loads(path.read_text())


def test_uad_track_on_a_video(tmp_path, detector):
    video = tmp_path / "in.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, (64, 64))
    for i in range(3000):
        writer.write(_frame(i))
    writer.release()
    run = tmp_path / "runs" / "exp"
    tracks = run / "tracks.csv"

    def tracking() -> bool:
        return tracks.is_file() and tracks.read_text().count("\n") >= 4

    args = ["uadlib.cli.track", "--model", str(detector), "--video", str(video), "--init-box", "20,16,36,28"]
    args += ["--threads", "1", "--project", str(tmp_path / "runs"), "--quiet"]
    rc, _, err = interrupt(args, tracking, tmp_path)
    assert_one_interrupt_line(rc, err, "uad-track")
    assert len(csv_rows(tracks)) >= 3
    for path in run.glob("*.json"):
        json.loads(path.read_text())
