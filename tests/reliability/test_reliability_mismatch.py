"""A model given data or a role it does not fit is refused in one line, exit status 2, before any work:
its task against the labels' format (uad-train, uad-val .pt and .onnx, uad-ablate), its input size against
--imgsz (a rectangular ONNX file validates), its kind (detector / action network) against the role
(uad-predict, uad-val, uad-track, the runtime), as .pt and as .onnx. An evaluation over no labelled
object is never a plain success."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from uadlib import build_model
from uadlib.core.compat import (
    ACTION_CHECKPOINT_FORMAT,
    ACTION_NET,
    DETECTOR,
    input_size_problem,
    label_task_problem,
    sniff_checkpoint_kind,
)
from uadlib.export import detector_metadata, export_onnx
from uadlib.models.checkpoint import save_checkpoint

from .conftest import exit_status, tiny_model_config

IMG = 64
RECT = (64, 96)  # height, width of the rectangular export


# ---------------------------------------------------------------------------------------------- fixtures
def _copy_with_labels(src_yaml: Path, dst: Path, convert) -> Path:
    """The images of ``src_yaml``'s set with each label file's text passed through ``convert``."""
    src = src_yaml.parent
    shutil.copytree(src / "images", dst / "images")
    for label in (src / "labels").rglob("*.txt"):
        out = dst / label.relative_to(src)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(convert(label.read_text()))
    shutil.copy(src_yaml, dst / "data.yaml")
    return dst / "data.yaml"


def _to_corners(text: str) -> str:
    """``c cx cy w h`` lines as ``c x1 y1 ... x4 y4`` (the box's four corners, an OBB label)."""
    out = []
    for line in text.splitlines():
        c, cx, cy, w, h = line.split()
        x1, x2 = float(cx) - float(w) / 2, float(cx) + float(w) / 2
        y1, y2 = float(cy) - float(h) / 2, float(cy) + float(h) / 2
        out.append(f"{c} {x1:.6f} {y1:.6f} {x2:.6f} {y1:.6f} {x2:.6f} {y2:.6f} {x1:.6f} {y2:.6f}")
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def data(tmp_path_factory, uad_1cls) -> dict[str, Path]:
    """The same images with axis-aligned labels (``aabb``), oriented labels (``obb``) and no labels (``empty``)."""
    root = tmp_path_factory.mktemp("mismatch_data")
    return {
        "aabb": uad_1cls,
        "obb": _copy_with_labels(uad_1cls, root / "obb", _to_corners),
        "empty": _copy_with_labels(uad_1cls, root / "empty", lambda text: ""),
    }


def _net(base: str = "yolov8.yaml"):
    torch.manual_seed(0)
    net = build_model(tiny_model_config(base), nc=1).eval()
    net.names = ["obstacle"]
    return net


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> dict[str, Path]:
    """Tiny untrained models of every kind, as checkpoints and as exported files."""
    from uadlib.export.action import export_action_net
    from uadlib.models.action_net import ActionNet, ActionNetConfig

    root = tmp_path_factory.mktemp("mismatch_models")
    det, obb = _net(), _net("yolov8-obb.yaml")
    out = {
        "det.pt": save_checkpoint(root / "det.pt", det),
        "obb.pt": save_checkpoint(root / "obb.pt", obb),
        "det.onnx": export_onnx(
            det, torch.zeros(1, 3, IMG, IMG), root / "det.onnx", metadata=detector_metadata(det, IMG)
        ),
        "rect.onnx": export_onnx(
            det, torch.zeros(1, 3, *RECT), root / "rect.onnx", metadata=detector_metadata(det, RECT)
        ),
        "obb.onnx": export_onnx(
            obb, torch.zeros(1, 3, IMG, IMG), root / "obb.onnx", metadata=detector_metadata(obb, IMG)
        ),
    }
    cfg = ActionNetConfig(patch_size=32, channels=(4, 8, 8), kernels=(5, 3, 3), strides=(1, 1, 1), fc=8, history=2)
    net = ActionNet(cfg).eval()
    out["action.onnx"], _ = export_action_net(net, root / "action.onnx", alpha=0.03, context=1.5)
    # what uad-track-train writes, reduced to what tells its kind: the tag, the weights, the layer sizes
    out["action.pt"] = root / "action.pt"
    torch.save({"format": ACTION_CHECKPOINT_FORMAT, "model": net.state_dict(), "net": cfg.to_dict()}, out["action.pt"])
    return out


@pytest.fixture(scope="module")
def frames(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("mismatch_frames")
    for i in range(2):
        img = np.full((72, 96, 3), 120, np.uint8)
        img[20:32, 30 + 2 * i : 46 + 2 * i] = (40, 40, 200)
        cv2.imwrite(str(root / f"{i:06d}.png"), img)
    return root


def _one_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# ---------------------------------------------------------------------------------------------- task vs labels
def _val(tmp_path: Path, model: Path, *extra: str) -> list[str]:
    return [str(model), "--workers", "0", "--project", str(tmp_path / "val"), "--no-plots", "--batch", "2", *extra]


VAL_TASK_CASES = [
    # (model, labels, the model's task, what the labels are named)
    ("obb.pt", "aabb", "'obb' model", "axis-aligned boxes (5 columns"),
    ("obb.onnx", "aabb", "'obb' model", "axis-aligned boxes (5 columns"),
    ("det.pt", "obb", "'detect' model", "oriented boxes (9 columns"),
    ("det.onnx", "obb", "'detect' model", "oriented boxes (9 columns"),
]


@pytest.mark.parametrize(
    ("model", "labels", "task", "named"), VAL_TASK_CASES, ids=[c[0] + "-on-" + c[1] for c in VAL_TASK_CASES]
)
def test_uad_val_refuses_labels_of_the_other_task(tmp_path, capsys, models, data, model, labels, task, named):
    from uadlib.cli.val import main

    argv = _val(tmp_path, models[model], "--data", str(data[labels]), "--imgsz", str(IMG))
    rc = exit_status(main, argv)
    captured = capsys.readouterr()
    line = _one_line(captured.err)
    assert rc == 2 and line.startswith("uad-val: ")
    assert task in line and named in line and ".txt" in line  # the model's task, the labels' format, a label file
    assert not (tmp_path / "val").exists()  # refused before any evaluation: no run folder


@pytest.mark.parametrize(("model", "labels"), [("obb.pt", "obb"), ("det.pt", "aabb"), ("obb.onnx", "obb")])
def test_uad_val_runs_a_model_on_labels_of_its_task(tmp_path, capsys, models, data, model, labels):
    from uadlib.cli.val import main

    rc = exit_status(main, _val(tmp_path, models[model], "--data", str(data[labels]), "--imgsz", str(IMG)))
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "labels are" not in err and "0 labelled objects" not in err
    assert (tmp_path / "val" / "exp" / "metrics.json").is_file()


def _model_yaml(tmp_path: Path, base: str) -> Path:
    path = tmp_path / base
    path.write_text(yaml.safe_dump(tiny_model_config(base), sort_keys=False))
    return path


@pytest.mark.parametrize(
    ("base", "labels", "task"), [("yolov8-obb.yaml", "aabb", "'obb' model"), ("yolov8.yaml", "obb", "'detect' model")]
)
def test_uad_train_refuses_labels_of_the_other_task_before_training(tmp_path, capsys, data, base, labels, task):
    from uadlib.cli.train import main

    argv = [f"model={_model_yaml(tmp_path, base)}", f"data={data[labels]}", "imgsz=64", "epochs=1", "batch=2",
            "workers=0", "plots=false", "val=false", f"project={tmp_path / 'runs'}", "progress=false"]  # fmt: skip
    rc = exit_status(main, argv)
    err = capsys.readouterr().err
    line = _one_line(err)
    assert rc == 2 and line.startswith("uad-train: error: ") and task in line and ".txt" in line
    runs = tmp_path / "runs"
    assert not runs.exists() or not any(runs.rglob("*.pt"))  # nothing trained
    assert not runs.exists() or not any(runs.rglob("results.csv"))


def test_uad_ablate_marks_an_arm_on_the_wrong_labels_failed_with_the_line(tmp_path, capsys, data):
    from uadlib.cli.ablate import main

    from ..ablate.conftest import micro_recipe, write_recipe

    arms = [{"name": "obb-on-boxes", "model": "yolov8-obb.yaml"}]
    recipe = write_recipe(tmp_path, micro_recipe(data["aabb"], arms))
    rc = exit_status(main, [str(recipe), "--project", str(tmp_path / "runs"), "--device", "cpu"])
    capsys.readouterr()
    assert rc != 0  # not a success
    (table,) = (tmp_path / "runs").rglob("table.csv")
    with table.open(newline="") as f:
        row = {r["arm"]: r for r in csv.DictReader(f)}["obb-on-boxes"]
    assert row["status"] == "failed" and "'obb' model" in row["error"] and "axis-aligned boxes" in row["error"]
    assert "\n" not in row["error"]


def test_an_evaluation_over_no_labelled_object_warns(tmp_path, capsys, models, data):
    from uadlib.cli.val import main

    rc = exit_status(main, _val(tmp_path, models["det.pt"], "--data", str(data["empty"]), "--imgsz", str(IMG)))
    err = capsys.readouterr().err
    assert rc == 0  # background images are valid data; the result is flagged, not refused
    warning = [ln for ln in err.splitlines() if "0 labelled objects" in ln]
    assert len(warning) == 1 and warning[0].startswith("uad-val: warning: ") and "'val'" in warning[0]


def test_training_that_validates_on_no_labelled_object_warns(tmp_path, capsys, data):
    from uadlib.cli.train import main

    argv = [f"model={_model_yaml(tmp_path, 'yolov8.yaml')}", f"data={data['empty']}", "imgsz=64", "epochs=1",
            "batch=2", "nbs=2", "workers=0", "plots=false", "close_mosaic=0", f"project={tmp_path / 'runs'}",
            "progress=false"]  # fmt: skip
    with pytest.warns(UserWarning, match="split 'val' has 0 labelled objects") as caught:  # on stderr from uad-train
        rc = exit_status(main, argv)
    assert rc == 0, capsys.readouterr().err
    assert sum("0 labelled objects" in str(w.message) for w in caught) == 1


def test_the_library_val_warns_too(tmp_path, models, data):
    from uadlib.engine.evaluate import val

    with pytest.warns(UserWarning, match="0 labelled objects"):
        val(str(models["det.pt"]), str(data["empty"]), imgsz=IMG, workers=0, project=None, plots=False)


def test_label_task_problem_takes_the_majority_and_leaves_polygons_alone():
    five, nine = {5: (10, "a.txt")}, {9: (10, "b.txt")}
    assert label_task_problem("detect", five) is None and label_task_problem("obb", nine) is None
    assert "a.txt" in label_task_problem("obb", five) and "b.txt" in label_task_problem("detect", nine)
    # a few stray lines of the other width are the scan report's business, not a task mismatch
    assert label_task_problem("obb", {9: (10, "b.txt"), 5: (3, "a.txt")}) is None
    assert label_task_problem("detect", {5: (10, "a.txt"), 9: (3, "b.txt")}) is None
    # segmentation polygons (odd widths other than 9) are a detect model's: read as their hulls
    assert label_task_problem("detect", {7: (4, "p.txt"), 13: (4, "p.txt")}) is None
    assert label_task_problem("detect", {}) is None


# ---------------------------------------------------------------------------------------------- input size
@pytest.mark.parametrize("flag", [[], ["--imgsz", "64,96"], ["--imgsz", "64x96"]], ids=["default", "comma", "x"])
def test_a_rectangular_onnx_file_validates(tmp_path, capsys, models, data, flag):
    from uadlib.cli.val import main

    rc = exit_status(main, _val(tmp_path, models["rect.onnx"], "--data", str(data["aabb"]), *flag))
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "imgsz 64x96" in captured.out and (tmp_path / "val" / "exp" / "metrics.json").is_file()


@pytest.mark.parametrize(
    ("model", "given", "exported", "advice"),
    [
        ("rect.onnx", "64", "64x96", "--imgsz 64,96"),
        ("rect.onnx", "96,64", "64x96", "--imgsz 64,96"),
        ("det.onnx", "64,96", "64x64", "pass --imgsz 64 or"),
        ("det.onnx", "96", "64x64", "pass --imgsz 64 or"),
    ],
)
def test_uad_val_names_the_files_size_and_the_flag_to_pass(
    tmp_path, capsys, models, data, model, given, exported, advice
):
    from uadlib.cli.val import main

    rc = exit_status(main, _val(tmp_path, models[model], "--data", str(data["aabb"]), "--imgsz", given))
    line = _one_line(capsys.readouterr().err)
    assert rc == 2 and model in line and f"exported for {exported} input" in line and advice in line
    assert "leave --imgsz out" in line and not (tmp_path / "val").exists()


@pytest.mark.parametrize("given", ["64,abc", "0,64", "64,96,32", "16,64", "64x", "x64"])
def test_a_bad_imgsz_value_is_one_line(tmp_path, capsys, models, given):
    from uadlib.cli.val import main

    rc = exit_status(main, _val(tmp_path, models["rect.onnx"], "--imgsz", given))
    line = _one_line(capsys.readouterr().err)
    assert rc == 2 and "--imgsz" in line


def test_a_checkpoint_validates_at_a_rectangular_size(tmp_path, capsys, models, data):
    from uadlib.cli.val import main

    rc = exit_status(main, _val(tmp_path, models["det.pt"], "--data", str(data["aabb"]), "--imgsz", "64,96"))
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "imgsz 64x96" in captured.out


def test_the_dataset_letterboxes_to_a_fixed_rectangle(data):
    from uadlib.data import YOLODataset
    from uadlib.data.dataset_yaml import load_dataset_yaml

    images = load_dataset_yaml(data["aabb"])["val"]
    square = YOLODataset(images, imgsz=96, verbose=False)
    rect = YOLODataset(images, imgsz=96, shape=RECT, verbose=False)
    assert tuple(square[0]["img"].shape) == (3, 96, 96) and tuple(rect[0]["img"].shape) == (3, *RECT)
    # the same objects, in the same place relative to the image content (boxes normalised to the letterbox)
    assert len(rect[0]["cls"]) == len(square[0]["cls"]) > 0


def test_the_runtime_names_the_value_to_pass():
    assert (
        input_size_problem("m.onnx", (64, 96), (64, 96)) is None
        and input_size_problem("m.onnx", (64, 96), None) is None
    )
    text = input_size_problem("m.onnx", (64, 96), (64, 64), "imgsz")
    assert "exported for 64x96 input" in text and "imgsz=(64, 96)" in text and "imgsz=64 given" in text


def test_the_runtime_detector_refuses_a_size_other_than_the_files(models):
    from uadlib.runtime import Detector, RuntimeInputError

    with pytest.raises(RuntimeInputError, match=r"pass imgsz=\(64, 96\)"):
        Detector(models["rect.onnx"], imgsz=64)
    det = Detector(models["rect.onnx"])
    assert det.imgsz == RECT and len(det(np.zeros((72, 96, 3), np.uint8))) >= 0  # letterboxed to the file's size
    with pytest.raises(RuntimeInputError, match="letterbox the images to 64x96"):
        det.forward(np.zeros((1, 3, 64, 64), np.float32))


# ---------------------------------------------------------------------------------------------- kind vs role
def test_the_kind_of_a_checkpoint_is_read_without_unpickling(models, tmp_path):
    assert sniff_checkpoint_kind(models["action.pt"]) == ACTION_NET
    assert sniff_checkpoint_kind(models["det.pt"]) == DETECTOR
    other = tmp_path / "x.pt"
    other.write_bytes(b"not a zip")
    assert sniff_checkpoint_kind(other) is None and sniff_checkpoint_kind(tmp_path / "missing.pt") is None


@pytest.mark.parametrize("model", ["action.onnx", "action.pt"])
def test_uad_val_refuses_an_action_network(tmp_path, capsys, models, data, model):
    from uadlib.cli.val import main

    rc = exit_status(main, _val(tmp_path, models[model], "--data", str(data["aabb"])))
    line = _one_line(capsys.readouterr().err)
    assert rc == 2 and model in line and "action network" in line and "detector" in line
    assert "export it with uad-export" not in line and "model_yaml" not in line  # not the misleading messages


@pytest.mark.parametrize("model", ["action.onnx", "action.pt"])
def test_uad_predict_refuses_an_action_network(tmp_path, capsys, models, frames, model):
    from uadlib.cli.predict import main

    argv = [str(frames), "--model", str(models[model]), "--project", str(tmp_path / "pred"), "--quiet"]
    rc = exit_status(main, argv)
    line = _one_line(capsys.readouterr().err)
    assert rc == 2 and model in line and "action network" in line and "detector" in line


def _track(tmp_path: Path, frames: Path, *extra: str) -> list[str]:
    return ["--video", str(frames), "--frames", "--threads", "1", "--project", str(tmp_path / "track"),
            "--name", "run", "--quiet", *extra]  # fmt: skip


TRACK_CASES = [
    # (arguments given the models, what the message must name)
    (["--method", "adnet", "--model", "det.onnx", "--init-box", "30,20,46,32"], ["det.onnx", "this is a detector"]),
    (["--method", "adnet", "--model", "det.pt", "--init-box", "30,20,46,32"], ["det.pt", "this is a detector"]),
    (["--method", "adnet", "--model", "action.pt", "--init-box", "30,20,46,32"], ["action.pt", "best.onnx"]),
    (["--method", "adnet", "--model", "action.onnx", "--detector", "action.onnx"], ["this is an action network"]),
    (["--method", "sap", "--model", "action.onnx", "--init-box", "30,20,46,32"], ["this is an action network"]),
    (["--method", "full", "--model", "action.onnx"], ["this is an action network"]),
]


@pytest.mark.parametrize(("args", "named"), TRACK_CASES, ids=["-".join(c[0][1:4:2]) for c in TRACK_CASES])
def test_uad_track_refuses_a_model_of_the_wrong_kind(tmp_path, capsys, models, frames, args, named):
    from uadlib.cli.track import main

    args = [str(models[a]) if a in models else a for a in args]
    rc = exit_status(main, _track(tmp_path, frames, *args))
    line = _one_line(capsys.readouterr().err)
    assert rc == 2 and line.startswith("uad-track: ") and all(n in line for n in named), line


def test_uad_track_runs_the_action_network_it_expects(tmp_path, capsys, models, frames):
    from uadlib.cli.track import main

    rc = exit_status(
        main,
        _track(
            tmp_path, frames, "--method", "adnet", "--model", str(models["action.onnx"]), "--init-box", "30,20,46,32"
        ),
    )
    assert rc == 0, capsys.readouterr().err


def test_the_library_readers_name_the_kind(models):
    from uadlib.models.checkpoint import read_checkpoint
    from uadlib.runtime import Detector, RuntimeInputError
    from uadlib.track.adnet import ActionNetSession

    with pytest.raises(RuntimeInputError, match="this is an action network"):
        Detector(models["action.onnx"])
    with pytest.raises(ValueError, match="this is an action network"):
        read_checkpoint(models["action.pt"])
    with pytest.raises(RuntimeInputError, match="this is a detector"):
        ActionNetSession(models["det.onnx"])
    with pytest.raises(RuntimeInputError, match="no such action-network file"):
        ActionNetSession(Path(models["det.onnx"]).with_name("missing.onnx"))
    assert ActionNetSession(models["action.onnx"]).patch_size == 32


@pytest.mark.parametrize("flag", ["--export", "--resume"])
def test_uad_track_train_refuses_a_detector_run(tmp_path, capsys, models, flag):
    from uadlib.cli.track_train import main

    run = tmp_path / "detector-run"
    (run / "weights").mkdir(parents=True)
    for name in ("best.pt", "last.pt"):
        shutil.copy(models["det.pt"], run / "weights" / name)
    rc = exit_status(main, [flag, str(run), "--project", str(tmp_path / "runs"), "--quiet"])
    line = _one_line(capsys.readouterr().err)
    assert rc == 2 and "this is a detector" in line and "uad-track-train needs an action network" in line


def test_the_format_tags_are_the_writers(models):
    from uadlib.core.compat import DETECTOR_FORMAT, checkpoint_kind, onnx_kind
    from uadlib.engine.action.checkpoint import CHECKPOINT_FORMAT
    from uadlib.export.action import action_net_metadata
    from uadlib.models.action_net import ActionNet, ActionNetConfig
    from uadlib.models.checkpoint import read_checkpoint

    assert detector_metadata(_net(), IMG)["format"] == DETECTOR_FORMAT
    assert onnx_kind(detector_metadata(_net(), IMG)) == DETECTOR
    assert onnx_kind(action_net_metadata(ActionNet(ActionNetConfig(patch_size=64)), 0.03, 1.5)) == ACTION_NET
    assert CHECKPOINT_FORMAT == ACTION_CHECKPOINT_FORMAT
    assert checkpoint_kind(read_checkpoint(models["det.pt"])) == DETECTOR
    assert checkpoint_kind(torch.load(models["action.pt"], weights_only=True)) == ACTION_NET
    assert onnx_kind({}) is None and checkpoint_kind([]) is None
