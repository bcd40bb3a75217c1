"""uad-val --protocol yolo|coco|both: the COCO tool's twelve lines on stdout, both protocols in metrics.json."""

import json

import cv2
import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.cli.val import main
from uadlib.metrics import COCO_KEYS
from uadlib.models import save_checkpoint


@pytest.fixture
def val_setup(tmp_path):
    """A 2-class checkpoint (untrained) and a dataset YAML of three 64x48 images; returns the CLI's first args."""
    torch.manual_seed(0)
    (tmp_path / "ds" / "images").mkdir(parents=True)
    (tmp_path / "ds" / "labels").mkdir()
    rng = np.random.default_rng(0)
    for k in range(3):
        cv2.imwrite(str(tmp_path / "ds" / "images" / f"im{k}.png"), rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
        (tmp_path / "ds" / "labels" / f"im{k}.txt").write_text("0 0.5 0.5 0.4 0.4\n1 0.2 0.3 0.1 0.2\n")
    (tmp_path / "data.yaml").write_text(f"path: {tmp_path / 'ds'}\ntrain: images\nval: images\nnames: [a, b]\n")
    ckpt = save_checkpoint(tmp_path / "w.pt", build_model("yolov8n.yaml", nc=2))
    common = ["--data", str(tmp_path / "data.yaml"), "--imgsz", "64", "--workers", "0", "--no-plots"]
    return [str(ckpt), *common, "--project", str(tmp_path / "runs")]


def test_protocols_print_and_save(val_setup, tmp_path, capsys):
    assert main([*val_setup, "--protocol", "both", "--name", "both"]) == 0
    out = capsys.readouterr().out
    assert "mAP50-95" in out  # the YOLO table
    lines = [s for s in out.splitlines() if s.startswith(" Average ")]
    assert len(lines) == 12
    assert lines[0].startswith(" Average Precision  (AP) @[ IoU=0.50:0.95 | area=   all | maxDets=100 ] = ")
    assert lines[8].startswith(" Average Recall     (AR) @[ IoU=0.50:0.95 | area=   all | maxDets=100 ] = ")
    saved = json.loads((tmp_path / "runs" / "both" / "metrics.json").read_text())
    assert saved["protocol"] == "both" and "mp" in saved and set(saved["coco"]) == set(COCO_KEYS)
    # the printed three decimals are the saved statistics
    assert lines[1].endswith(f"= {saved['coco']['map50']:0.3f}")

    assert main([*val_setup, "--protocol", "coco", "--name", "coco"]) == 0
    out = capsys.readouterr().out
    assert "mAP50-95" not in out and sum(s.startswith(" Average ") for s in out.splitlines()) == 12
    coco = json.loads((tmp_path / "runs" / "coco" / "metrics.json").read_text())
    assert coco["protocol"] == "coco" and "mp" not in coco
    assert {k: coco[k] for k in COCO_KEYS} == pytest.approx(saved["coco"])

    assert main([*val_setup, "--name", "yolo"]) == 0  # the default stays the YOLO convention
    yolo = json.loads((tmp_path / "runs" / "yolo" / "metrics.json").read_text())
    assert "coco" not in yolo and "protocol" not in yolo and yolo["map50_95"] == pytest.approx(saved["map50_95"])
    assert " Average " not in capsys.readouterr().out


def test_bad_protocol_is_one_line_exit_2(capsys):
    assert main(["w.pt", "--protocol", "voc"]) == 2
    err = capsys.readouterr().err
    assert err == "uad-val: --protocol: expected one of yolo, coco, both, got 'voc'\n"


def test_threads_are_a_flag_and_automatic_by_default(val_setup, capsys):
    assert main([*val_setup, "--name", "two", "--threads", "2"]) == 0
    assert torch.get_num_threads() == 2  # tests/conftest.py's one_thread restores it after the test
    assert "uad-val: 2 torch thread(s) (threads key)" in capsys.readouterr().out
    assert main([*val_setup, "--name", "auto"]) == 0
    assert "torch thread(s) (automatic: " in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_:  # a parser error: one line
        main([*val_setup, "--threads", "0"])
    assert exit_.value.code == 2
    assert "--threads: expected a positive integer, got 0" in capsys.readouterr().err
