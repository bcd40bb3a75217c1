"""uad-export: the success output and every user mistake (exit status 2, one line, no traceback)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from uadlib import build_model
from uadlib.cli.export import main
from uadlib.export import read_metadata
from uadlib.models import save_checkpoint

ROOT = Path(__file__).resolve().parents[2]


def _cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "uadlib.cli.export", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=600,
    )


def _one_line_error(err: str, *words: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("uad-export:") and "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.mark.slow  # a new interpreter that imports torch (in-process tests cover the same paths)
def test_cli_success_through_python_m(tmp_path):
    out = tmp_path / "x.onnx"
    res = _cli("yolov8n.yaml", "--imgsz", "60", "90", "--nc", "2", "--out", str(out), "--threads", "1")
    assert res.returncode == 0, res.stderr
    # 60x90 is not a multiple of stride 32: rounded up, with a one-line warning
    assert "warning" in res.stderr and "64x96" in res.stderr and "Traceback" not in res.stderr
    text = res.stdout
    assert "MB" in text and "max |diff|" in text and "latency" in text and f"saved to {out}" in text
    assert out.is_file() and read_metadata(out)["imgsz"] == [64, 96]


@pytest.mark.slow  # a new interpreter that imports torch (in-process tests cover the same paths)
def test_cli_error_through_python_m(tmp_path):
    res = _cli(str(tmp_path / "missing.pt"))
    assert res.returncode == 2
    _one_line_error(res.stderr, "not found", "missing.pt")


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    path = tmp_path_factory.mktemp("w") / "best.pt"
    torch.manual_seed(0)
    save_checkpoint(path, build_model("uad-yolov8-v4.yaml"))
    return path


def _errors(argv, capsys, *words):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    _one_line_error(capsys.readouterr().err, *words)


def test_missing_and_corrupt_weights(tmp_path, capsys):
    _errors([str(tmp_path / "gone.pt")], capsys, "not found")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00garbage")
    _errors([str(bad)], capsys, "bad.pt", "not a readable")
    _errors(["nosuchmodel.yaml"], capsys, "neither a YAML file nor a zoo name")


def test_bad_imgsz(capsys):
    _errors(["yolov8n.yaml", "--imgsz", "0"], capsys, "imgsz")
    _errors(["yolov8n.yaml", "--imgsz", "1", "2", "3"], capsys, "--imgsz")
    _errors(["yolov8n.yaml", "--imgsz", "big"], capsys, "--imgsz")


def test_int8_needs_calib_and_a_good_yaml(weights, tmp_path, capsys):
    _errors([str(weights), "--int8"], capsys, "--calib")
    broken = tmp_path / "broken.yaml"
    broken.write_text("names: [a\ntrain: [")
    _errors([str(weights), "--int8", "--calib", str(broken), "--imgsz", "64"], capsys, "calibration", "broken.yaml")
    empty = tmp_path / "nothing.yaml"
    empty.write_text(f"path: {tmp_path}\ntrain: no_such_dir\nnames: [a]\n")
    _errors([str(weights), "--int8", "--calib", str(empty), "--imgsz", "64"], capsys, "does not exist")
    _errors([str(weights), "--int8", "--calib", str(tmp_path / "absent.yaml"), "--imgsz", "64"], capsys, "absent.yaml")


def test_opset_too_low_and_other_mistakes(weights, capsys):
    _errors([str(weights), "--opset", "15", "--imgsz", "64"], capsys, "opset 15", "too low")
    _errors([str(weights), "--opset", "17", "--deform-op", "DeformConv", "--imgsz", "64"], capsys, "opset 17")
    _errors([str(weights), "--nc", "3"], capsys, "nc")
    _errors([str(weights), "--half", "--int8"], capsys, "not allowed")
    _errors([str(weights), "--batch", "0", "--imgsz", "64"], capsys, "batch")
