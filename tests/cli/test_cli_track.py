"""uad-track: a folder or a video in, tracks.csv with boxes and commands, annotated frames or a video and a
summary out; bad input gets one line and exit status 2."""

from __future__ import annotations

import csv
import json
import sys

import cv2
import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.cli.track import main
from uadlib.export import detector_metadata, export_onnx


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A tiny untrained detector: what it finds does not matter here, only that the tracker runs it."""
    torch.manual_seed(0)
    net = build_model("yolov8n.yaml", nc=1).eval()
    net.names = ["drone"]
    path = tmp_path_factory.mktemp("track_model") / "det.onnx"
    return export_onnx(net, torch.zeros(1, 3, 64, 64), path, metadata=detector_metadata(net, (64, 64)))


def _frame(i: int) -> np.ndarray:
    img = np.full((72, 96, 3), 120, np.uint8)
    img[20 + i : 32 + i, 30 + 2 * i : 46 + 2 * i] = (40, 40, 200)
    return img


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("track_frames")
    for i in range(3):
        cv2.imwrite(str(root / f"{i:06d}.png"), _frame(i))
    return root


def _rows(run):
    with (run / "tracks.csv").open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("method", ["sap", "full"])
def test_a_folder_gives_one_row_per_frame_and_annotated_frames(model, folder, tmp_path, capsys, method):
    rc = main(["--model", str(model), "--video", str(folder), "--method", method, "--frames", "--threads", "1",
               "--init-box", "30,20,46,32", "--project", str(tmp_path), "--name", "run", "--quiet"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0
    run = tmp_path / "run"
    rows = _rows(run)
    assert [r["frame"] for r in rows] == ["000000", "000001", "000002"]
    assert all(r["action"] for r in rows) and all(r["vz"] != "" for r in rows)
    assert all(r["capture_time"] == "" for r in rows)  # files have no capture time; live sources do
    if method == "sap":  # started from the given box: the first frame has a box (found or predicted)
        assert rows[0]["lost"] == "0" and rows[0]["x1"] != "" and rows[0]["crop_x1"] != ""
    else:  # the full-frame baseline searches the whole frame
        assert rows[0]["crop_x2"] == "96.00" and rows[0]["crop_y2"] == "72.00"
    assert sorted(p.name for p in (run / "frames").iterdir()) == ["000000.jpg", "000001.jpg", "000002.jpg"]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["frames"] == 3 and summary["method"] == method and sum(summary["actions"].values()) == 3
    assert "frames/s" in out and "Results saved to" in out


def test_a_video_gives_an_annotated_video(model, tmp_path, capsys):
    video = tmp_path / "in.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, (96, 72))
    for i in range(4):
        writer.write(_frame(i))
    writer.release()
    rc = main(["--model", str(model), "--video", str(video), "--project", str(tmp_path), "--name", "v", "--quiet"])
    assert rc == 0
    run = tmp_path / "v"
    assert [r["index"] for r in _rows(run)] == ["0", "1", "2", "3"]
    outs = [p for p in run.iterdir() if p.name.startswith("track.")]
    assert len(outs) == 1
    cap = cv2.VideoCapture(str(outs[0]))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 4
    cap.release()


def test_adnet_without_its_module_is_one_line(model, folder, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "uadlib.track.adnet", None)  # import fails as if the module were missing
    rc = main(["--model", str(model), "--video", str(folder), "--method", "adnet", "--init-box", "1,1,5,5",
               "--project", str(tmp_path)])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "action-decision tracker is not available" in err[0]


@pytest.mark.parametrize(
    "case, expect",
    [
        ("missing_model", "no such"),
        ("not_onnx", "not an ONNX model"),
        ("missing_video", "no such file or folder"),
        ("empty_folder", "no images or videos"),
        ("bad_box", "X1,Y1,X2,Y2"),
        ("inverted_box", "X2 > X1"),
        ("bad_method", "invalid choice"),
        ("adnet_without_start", "needs --init-box"),
        ("detector_without_adnet", "--detector applies to --method adnet only"),
        ("bad_conf", "[0, 1]"),
        ("no_video", "required"),
    ],
)
def test_bad_input_gets_one_line_and_status_2(model, folder, tmp_path, capsys, case, expect):
    (tmp_path / "bad.onnx").write_bytes(b"definitely not a protobuf")
    (tmp_path / "empty").mkdir()
    base = {"--model": str(model), "--video": str(folder)}
    extra: list[str] = []
    if case == "missing_model":
        base["--model"] = str(tmp_path / "nope.onnx")
    elif case == "not_onnx":
        base["--model"] = str(tmp_path / "bad.onnx")
    elif case == "missing_video":
        base["--video"] = str(tmp_path / "nope.mp4")
    elif case == "empty_folder":
        base["--video"] = str(tmp_path / "empty")
    elif case == "bad_box":
        extra = ["--init-box", "1,2,3"]
    elif case == "inverted_box":
        extra = ["--init-box", "5,5,1,1"]
    elif case == "bad_method":
        extra = ["--method", "kcf"]
    elif case == "adnet_without_start":
        extra = ["--method", "adnet"]
    elif case == "detector_without_adnet":
        extra = ["--detector", str(model)]
    elif case == "bad_conf":
        extra = ["--conf", "2"]
    elif case == "no_video":
        del base["--video"]
    argv = [v for kv in base.items() for v in kv] + extra + ["--project", str(tmp_path / "runs"), "--quiet"]
    assert _status(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and expect in err[0], captured.err
    assert "Traceback" not in captured.err
    if case in ("missing_video", "empty_folder"):
        assert not (tmp_path / "runs").exists()  # no run folder for a source that is not there


def _status(argv: list[str]) -> int:
    """main's return value, or the status it exits with (argparse exits from inside)."""
    try:
        return main(argv)
    except SystemExit as e:
        return int(e.code)
