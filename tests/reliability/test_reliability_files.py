"""Every file the library reads, broken every way: empty, random bytes, truncated (the first half of
a valid file), the wrong type (another kind of file under this one's suffix) and missing.

Each command refuses it with exit status 2, one message naming the file, no traceback, and
nothing left behind; the calibration loader raises its own ``CalibrationFileError`` naming the
file. Unreadable images are the exception that proves the rule: ``uad-predict`` skips one with a
warning and goes on (exit 0) while another image is usable, and exits 2 when none is.

The CLIs run in-process (``main([...])`` returns the exit status); the valid originals are tiny
(yolov8n at width 1/16, one class, 64 px) and built once per module.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from uadlib.cli import ablate, avoid, export, info, predict, track, track_train, train, val
from uadlib.export import detector_metadata, export_onnx
from uadlib.models import DetectionModel
from uadlib.models.checkpoint import save_checkpoint
from uadlib.stereo import CalibrationFileError, load_calibration, rectify, save_calibration

from .conftest import tiny_model_config

CORRUPTIONS = ("empty", "random", "truncated", "wrong-type", "missing")


# ---------------------------------------------------------------- the valid originals
def _tiny_config() -> dict:
    cfg = tiny_model_config("yolov8n.yaml")
    cfg["nc"] = 1
    return cfg


@pytest.fixture(scope="module")
def originals(tmp_path_factory, uad_1cls) -> dict[str, Path]:
    """One small valid file of every kind the library reads, keyed by kind."""
    root = tmp_path_factory.mktemp("originals")
    model_yaml = root / "tiny.yaml"
    model_yaml.write_text(yaml.safe_dump(_tiny_config()))
    model = DetectionModel(_tiny_config()).eval()
    ckpt = save_checkpoint(root / "tiny.pt", model)
    onnx = export_onnx(model, torch.zeros(1, 3, 64, 64), root / "tiny.onnx", metadata=detector_metadata(model, 64))
    recipe = root / "recipe.yaml"
    # one flow mapping: cut anywhere, it is invalid YAML (a block-style file cut at a line end still
    # parses: the loss of the later keys cannot be seen in it)
    keys = {"model": str(model_yaml), "data": str(uad_1cls), "imgsz": 64, "epochs": 1, "batch": 2, "workers": 0}
    recipe.write_text(yaml.safe_dump(keys, sort_keys=False, default_flow_style=True, width=10_000))
    K = np.array([[70.0, 0, 32.0], [0, 70.0, 24.0], [0, 0, 1]])
    D = np.zeros(5)
    calib = save_calibration(rectify((64, 48), K, D, K, D, np.eye(3), np.array([-0.1, 0, 0])), root / "rig.yaml")
    image = root / "image.png"
    cv2.imwrite(str(image), np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8))
    ablation = root / "ablation.yaml"
    train_keys = {"data": str(uad_1cls), "imgsz": 64, "epochs": 1, "batch": 2, "workers": 0}
    arms = [{"name": "a", "model": str(model_yaml)}]
    ablation.write_text(_flow_yaml({"name": "bad", "train": train_keys, "arms": arms}))
    action_config = root / "action.yaml"
    action_config.write_text(_flow_yaml({"seed": 0, "sequences": 1, "sequence_frames": 4, "epochs": 1, "episodes": 1}))
    return {
        "data": uad_1cls,
        "model-yaml": model_yaml,
        "recipe": recipe,
        "checkpoint": ckpt,
        "onnx": onnx,
        "calibration": calib,
        "image": image,
        "ablation-recipe": ablation,
        "action-config": action_config,
    }


def _flow_yaml(mapping: dict) -> str:
    return yaml.safe_dump(mapping, sort_keys=False, default_flow_style=True, width=10_000)


# the file put under another kind's suffix for "wrong-type"
WRONG_TYPE = {
    "data": "image",  # a PNG renamed .yaml
    "model-yaml": "image",
    "recipe": "image",
    "calibration": "image",
    "checkpoint": "model-yaml",  # a YAML renamed .pt
    "onnx": "checkpoint",  # a .pt renamed .onnx
    "image": "model-yaml",  # a YAML renamed .png
    "ablation-recipe": "image",
    "action-config": "image",
}
SUFFIX = {"data": ".yaml", "model-yaml": ".yaml", "recipe": ".yaml", "calibration": ".yaml"}
SUFFIX |= {"checkpoint": ".pt", "onnx": ".onnx", "image": ".png", "ablation-recipe": ".yaml", "action-config": ".yaml"}


def broken(originals: dict[str, Path], kind: str, corruption: str, folder: Path) -> Path:
    """``folder/bad-KIND-CORRUPTION.SUFFIX``, written broken (or not at all, for "missing")."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"bad-{kind}-{corruption}{SUFFIX[kind]}"
    if corruption == "empty":
        path.write_bytes(b"")
    elif corruption == "random":
        path.write_bytes(random.Random(0).randbytes(4096))
    elif corruption == "truncated":
        data = originals[kind].read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif corruption == "wrong-type":
        path.write_bytes(originals[WRONG_TYPE[kind]].read_bytes())
    return path


def tree(root: Path) -> set[Path]:
    return set(root.rglob("*"))


# ---------------------------------------------------------------- how each file reaches the library
# (route, file kind, argv of (bad file, originals, tmp_path), main)
Argv = Callable[[Path, dict, Path], list[str]]
TRAIN_FAST = ["imgsz=64", "epochs=1", "batch=2", "nbs=2", "workers=0", "progress=false", "plots=false"]


def _train_data(bad: Path, o: dict, t: Path) -> list[str]:
    return [f"model={o['model-yaml']}", f"data={bad}", f"project={t / 'runs'}", *TRAIN_FAST]


def _train_recipe(bad: Path, o: dict, t: Path) -> list[str]:
    return [str(bad), f"project={t / 'runs'}", *TRAIN_FAST]


def _val(model: str, data: str, t: Path) -> list[str]:
    return [model, "--data", data, "--workers", "0", "--project", str(t / "runs"), "--no-plots"]


def _predict(source: Path, model: Path, t: Path) -> list[str]:
    return [str(source), "--model", str(model), "--project", str(t / "runs"), "--quiet"]


def _track(model: Path, video: Path, t: Path) -> list[str]:
    return [
        "--model",
        str(model),
        "--video",
        str(video),
        "--init-box",
        "8,8,40,32",
        "--project",
        str(t / "runs"),
        "--quiet",
    ]


def _avoid(left: Path, model: Path, calib: Path, t: Path) -> list[str]:
    return [str(left), str(left), "--model", str(model), "--calib", str(calib), "--project", str(t / "runs"), "--quiet"]


def _ablate(bad: Path, o: dict, t: Path) -> list[str]:
    return [str(bad), "--project", str(t / "runs")]


def _track_train(bad: Path, o: dict, t: Path) -> list[str]:
    return [str(bad), "--project", str(t / "runs"), "--quiet"]


ROUTES: list[tuple[str, str, Argv, Callable[[list[str]], int]]] = [
    ("train-data", "data", _train_data, train.main),
    ("val-data", "data", lambda b, o, t: _val(str(o["checkpoint"]), str(b), t), val.main),
    ("info-model-yaml", "model-yaml", lambda b, o, t: [str(b), "--no-flops"], info.main),
    ("train-recipe", "recipe", _train_recipe, train.main),
    ("val-checkpoint", "checkpoint", lambda b, o, t: _val(str(b), str(o["data"]), t), val.main),
    ("export-checkpoint", "checkpoint", lambda b, o, t: [str(b), "--imgsz", "64"], export.main),
    ("predict-checkpoint", "checkpoint", lambda b, o, t: _predict(o["image"], b, t), predict.main),
    ("resume-checkpoint", "checkpoint", lambda b, o, t: ["--resume", str(b)], train.main),
    ("val-onnx", "onnx", lambda b, o, t: _val(str(b), str(o["data"]), t), val.main),
    ("predict-onnx", "onnx", lambda b, o, t: _predict(o["image"], b, t), predict.main),
    ("predict-image", "image", lambda b, o, t: _predict(b, o["onnx"], t), predict.main),
    ("track-onnx", "onnx", lambda b, o, t: _track(b, o["image"], t), track.main),
    ("track-image", "image", lambda b, o, t: _track(o["onnx"], b, t), track.main),
    ("avoid-onnx", "onnx", lambda b, o, t: _avoid(o["image"], b, o["calibration"], t), avoid.main),
    ("avoid-calibration", "calibration", lambda b, o, t: _avoid(o["image"], o["onnx"], b, t), avoid.main),
    ("avoid-image", "image", lambda b, o, t: _avoid(b, o["onnx"], o["calibration"], t), avoid.main),
    ("ablate-recipe", "ablation-recipe", _ablate, ablate.main),
    ("track-train-config", "action-config", _track_train, track_train.main),
    ("track-train-resume", "checkpoint", lambda b, o, t: ["--resume", str(b), "--quiet"], track_train.main),
]
CASES = [(route, corruption) for route, *_ in ROUTES for corruption in CORRUPTIONS]
_BY_ROUTE = {route: (kind, argv, main) for route, kind, argv, main in ROUTES}


@pytest.mark.parametrize(("route", "corruption"), CASES, ids=[f"{r}-{c}" for r, c in CASES])
def test_a_broken_file_is_named_in_one_message_exit_2_and_leaves_nothing(
    tmp_path, originals, capsys, route, corruption
):
    kind, argv, main = _BY_ROUTE[route]
    bad = broken(originals, kind, corruption, tmp_path / "in")
    before = tree(tmp_path)
    rc = main(argv(bad, originals, tmp_path))
    out, err = capsys.readouterr()
    assert rc == 2, (rc, out, err)
    assert bad.name in err, err
    assert "Traceback" not in out + err, err
    assert "weights_only" not in err.replace("torch.load(weights_only=True)", ""), err  # no torch advice
    assert len([ln for ln in err.splitlines() if ": warning: " not in ln]) == 1, err  # one line, bar warnings
    left = tree(tmp_path) - before  # at most the (empty) project folder: no run folder, no output
    assert left <= {tmp_path / "runs"} and not any((tmp_path / "runs").glob("*")), sorted(map(str, left))


@pytest.mark.parametrize("corruption", CORRUPTIONS)
def test_a_broken_calibration_file_raises_calibration_file_error_naming_it(tmp_path, originals, corruption):
    bad = broken(originals, "calibration", corruption, tmp_path)
    with pytest.raises(CalibrationFileError) as info_:
        load_calibration(bad)
    assert str(bad) in str(info_.value) and info_.value.path == str(bad)


@pytest.mark.parametrize("corruption", [c for c in CORRUPTIONS if c != "missing"])
def test_an_unreadable_image_among_good_ones_is_skipped_with_a_warning_and_counted(
    tmp_path, originals, capsys, corruption
):
    folder = tmp_path / "images"
    broken(originals, "image", corruption, folder)
    (folder / "good.png").write_bytes(originals["image"].read_bytes())
    rc = predict.main(_predict(folder, originals["onnx"], tmp_path))
    out, err = capsys.readouterr()
    assert rc == 0, (out, err)
    assert f"bad-image-{corruption}.png" in err and "skipped" in err, err
    assert "1 images, 1 skipped" in out, out
    assert "Traceback" not in out + err
