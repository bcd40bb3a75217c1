"""uad-predict: sources, outputs, the same labels from .pt and .onnx, and one-line errors (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from uadlib.cli.predict import main
from uadlib.runtime.sources import resolve_source


@pytest.fixture(scope="module")
def source_dir(tmp_path_factory, make_scene):
    """Three images (jpg, png, a gray png) and one file that is not an image."""
    root = tmp_path_factory.mktemp("predict_src")
    cv2.imwrite(str(root / "a.jpg"), make_scene(200, 300, 0))
    cv2.imwrite(str(root / "b.png"), make_scene(240, 180, 1))
    cv2.imwrite(str(root / "c.png"), cv2.cvtColor(make_scene(120, 160, 2), cv2.COLOR_BGR2GRAY))
    (root / "broken.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    (root / "notes.txt").write_text("ignored: not an image suffix")
    return root


def _run(capsys, *argv):
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:  # argparse's exit on a bad command line
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


def test_folder_to_drawn_images_labels_and_json(capsys, source_dir, det_onnx, tmp_path):
    rc, out, err = _run(
        capsys, source_dir, "--model", det_onnx, "--project", tmp_path, "--save-json", "--quiet", "--conf", "0.3"
    )
    assert rc == 0, err
    run = tmp_path / "exp"
    assert f"Results saved to {run}" in out and "images/s" in out and "1 skipped" in out
    assert "broken.jpg" in err and "skipped" in err and "Traceback" not in err
    written = sorted(p.name for p in run.glob("*.*") if p.name != ".lock")  # .lock: the run's ownership
    assert written == ["a.jpg", "b.png", "c.png", "predictions.json"]
    assert cv2.imread(str(run / "a.jpg")).shape == (200, 300, 3)
    assert sorted(p.name for p in (run / "labels").iterdir()) == ["a.txt", "b.txt", "c.txt"]
    records = json.loads((run / "predictions.json").read_text())
    assert [r["source"].rsplit("/", 1)[-1] for r in records] == ["a.jpg", "b.png", "c.png"]
    assert (records[0]["height"], records[0]["width"]) == (200, 300)
    lines = (run / "labels" / "a.txt").read_text().splitlines()
    assert len(lines) == len(records[0]["detections"]) > 0
    for line in lines:
        cls, *vals = line.split()
        assert int(cls) in (0, 1, 2) and len(vals) == 4 and all(0 <= float(v) <= 1 for v in vals)


def test_a_closed_stdout_does_not_take_the_predictions_with_it(source_dir, det_onnx, tmp_path, close_stdout):
    close_stdout()
    try:
        main([str(source_dir), "--model", str(det_onnx), "--project", str(tmp_path), "--save-json", "--quiet"])
    except BrokenPipeError:
        pass  # the summary could not be printed; what matters is what stays on disk
    run = tmp_path / "exp"
    assert len(json.loads((run / "predictions.json").read_text())) == 3
    assert sorted(p.name for p in (run / "labels").iterdir()) == ["a.txt", "b.txt", "c.txt"]


def test_next_free_run_name_is_the_engines(capsys, source_dir, det_onnx, tmp_path):
    args = (
        source_dir / "a.jpg",
        "--model",
        det_onnx,
        "--project",
        tmp_path / "runs",
        "--name",
        "demo",
        "--quiet",
        "--no-draw",
        "--no-save-txt",
    )
    assert _run(capsys, *args)[0] == 0 and _run(capsys, *args)[0] == 0
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["demo", "demo2"]
    # nothing asked for, nothing written (but the run's ownership record, .lock)
    assert [p.name for p in (tmp_path / "runs" / "demo").iterdir()] == [".lock"]


def test_checkpoint_and_onnx_write_the_same_labels(capsys, source_dir, det_pt, det_onnx, tmp_path, match):
    for model, name in ((det_pt, "pt"), (det_onnx, "onnx")):
        rc, _, err = _run(
            capsys,
            source_dir,
            "--model",
            model,
            "--project",
            tmp_path,
            "--name",
            name,
            "--quiet",
            "--save-conf",
            "--no-draw",
            "--conf",
            "0.3",
        )
        assert rc == 0, err
    for stem in ("a", "b", "c"):
        rows = [
            np.loadtxt(tmp_path / name / "labels" / f"{stem}.txt", ndmin=2).reshape(-1, 6) for name in ("pt", "onnx")
        ]
        # columns: cls, cx, cy, w, h, conf -> (boxes..., conf, cls) for the matcher
        pt, onnx = (np.concatenate((r[:, 1:5], r[:, 5:6], r[:, :1]), 1) for r in rows)
        match(pt, onnx, atol=1e-3, conf_atol=2e-4)


def test_obb_labels_are_corner_lines(capsys, source_dir, obb_onnx, tmp_path):
    rc, _, err = _run(
        capsys, source_dir / "a.jpg", "--model", obb_onnx, "--project", tmp_path, "--quiet", "--conf", "0.3"
    )
    assert rc == 0, err
    lines = (tmp_path / "exp" / "labels" / "a.txt").read_text().splitlines()
    assert lines and all(len(line.split()) == 9 for line in lines)


def test_glob_and_video_sources(capsys, source_dir, det_onnx, tmp_path, make_scene):
    video = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (160, 120))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MPEG-4 video")
    for i in range(4):
        writer.write(make_scene(120, 160, 10 + i))
    writer.release()
    assert [p.name for p in resolve_source(str(source_dir / "*.png"))] == ["b.png", "c.png"]
    rc, out, err = _run(capsys, video, "--model", det_onnx, "--project", tmp_path / "runs", "--quiet", "--conf", "0.3")
    assert rc == 0, err
    run = tmp_path / "runs" / "exp"
    assert sorted(p.name for p in (run / "labels").iterdir()) == [f"clip_{i}.txt" for i in range(4)]
    drawn = cv2.VideoCapture(str(run / "clip.mp4"))
    assert drawn.isOpened() and int(drawn.get(cv2.CAP_PROP_FRAME_COUNT)) == 4
    drawn.release()
    assert "4 images" in out


def _one_line_error(rc, err, *needles):
    assert rc == 2, err
    assert err.startswith("uad-predict: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err


def test_user_mistakes_end_in_one_line_and_status_2(capsys, source_dir, det_onnx, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    (tmp_path / "fake.onnx").write_text("not a model")
    (tmp_path / "model.txt").write_text("what")
    unreadable = tmp_path / "unreadable"
    unreadable.mkdir()
    (unreadable / "x.jpg").write_bytes(b"nope")
    img = source_dir / "a.jpg"
    cases = [
        ((tmp_path / "missing", "--model", det_onnx), ["missing: no such file or folder"]),
        ((empty, "--model", det_onnx), ["no images or videos in this folder"]),
        ((tmp_path / "*.jpg", "--model", det_onnx), ["no images or videos match this pattern"]),
        ((img, "--model", tmp_path / "fake.onnx"), ["fake.onnx: not an ONNX model"]),
        ((img, "--model", tmp_path / "gone.onnx"), ["gone.onnx: no such model file"]),
        ((img, "--model", tmp_path / "gone.pt"), ["gone.pt: no such model file"]),
        ((img, "--model", tmp_path / "model.txt"), ["expected a .onnx file or a .pt checkpoint"]),
        ((img, "--model", det_onnx, "--imgsz", "320"), ["exported for 160x160 input"]),
        ((img, "--model", det_onnx, "--conf", "2"), ["--conf", "[0, 1]"]),
        ((img, "--model", det_onnx, "--threads", "0"), ["--threads", "positive integer"]),
        ((img, "--model", det_onnx, "--classes", "car"), ["--classes", "class ids"]),
        ((img, "--model", det_onnx, "--classes", "7"), ["classes [7] out of range"]),
        ((img, "--model", det_onnx, "--device", "tpu"), ["--device 'tpu'"]),
        ((img,), ["--model"]),
    ]
    for argv, needles in cases:
        rc, _, err = _run(capsys, *argv, "--project", tmp_path / "runs", "--quiet")
        _one_line_error(rc, err, *needles)
    assert not (tmp_path / "runs").exists()  # no run folder for a run that could not start
    rc, out, err = _run(capsys, unreadable, "--model", det_onnx, "--project", tmp_path / "runs", "--quiet")
    assert rc == 2 and "none of the 1 images could be read" in err and "x.jpg" in err


def test_bad_flags_exit_2_with_one_line(source_dir, det_onnx):
    """argparse errors, in a real process: one line naming the flag, status 2."""
    for flags, needle in ((["--conf", "2"], "--conf"), (["--max-det", "-1"], "--max-det"), ([], "--model")):
        argv = (
            [sys.executable, "-m", "uadlib.cli.predict", str(source_dir)]
            + (["--model", str(det_onnx)] if flags else [])
            + flags
        )
        proc = subprocess.run(argv, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and needle in proc.stderr, proc.stderr


def test_help_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "uadlib.cli.predict", "--help"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and "--save-txt" in proc.stdout and "--no-draw" in proc.stdout
