"""uadlib.val: the numbers uad-val writes, for a checkpoint, its ONNX export and a DetectionModel; the results
object's dict round-trips through JSON; bad inputs raise the library's one-line errors and leave no folder."""

import contextlib
import dataclasses
import io
import json
from pathlib import Path

import pytest
import torch

from uadlib.cli.val import main as uad_val
from uadlib.engine import train
from uadlib.engine.evaluate import val
from uadlib.engine.run_results import ValResults
from uadlib.engine.validator import ClassCountMismatch
from uadlib.export import export_detector
from uadlib.metrics import COCO_KEYS
from uadlib.models import load_model, read_checkpoint
from uadlib.models.checkpoint import model_from_checkpoint

from .conftest import tiny_model_config

COMMON = {"imgsz": 64, "workers": 0, "plots": False}


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory, uad_1cls) -> Path:
    """A one-epoch checkpoint of a tiny model on the one-class set, its class logits' bias zeroed so that it
    scores every anchor at 0.5: dozens of detections per image go through NMS and the matching (a model
    this young places none of them well enough to count: its APs are 0, its confusion matrix is not)."""
    root = tmp_path_factory.mktemp("evaluate")
    torch.manual_seed(0)
    cfg = {"model": tiny_model_config(), "data": str(uad_1cls), "imgsz": 64, "epochs": 1, "batch": 2, "nbs": 2}
    cfg.update(workers=0, project=str(root / "runs"), progress=False, verbose=False, plots=False, val=False)
    last = train({**cfg, "close_mosaic": 0}) / "weights" / "last.pt"
    ckpt = read_checkpoint(last)
    model = model_from_checkpoint(ckpt)
    with torch.no_grad():
        for seq in model.head.cv3:
            seq[-1].bias.zero_()
    ckpt["model"] = model.state_dict()
    torch.save(ckpt, root / "confident.pt")
    return root / "confident.pt"


@pytest.fixture(scope="module")
def onnx_file(checkpoint) -> Path:
    with contextlib.redirect_stdout(io.StringIO()):  # the export reports its verification; only the file matters
        return export_detector(checkpoint, checkpoint.with_suffix(".onnx"), imgsz=64)


def _cli_metrics(tmp_path: Path, model: Path, *extra: str) -> dict:
    argv = [str(model), "--imgsz", "64", "--workers", "0", "--no-plots", "--project", str(tmp_path / "cli"), *extra]
    assert uad_val(argv) == 0
    return json.loads((tmp_path / "cli" / "exp" / "metrics.json").read_text())


def _without_speed(metrics: dict) -> dict:
    return {k: v for k, v in metrics.items() if k != "speed"}  # timings differ run to run


def _check_equal(results: ValResults, saved: dict) -> None:
    assert _without_speed(results.to_dict()) == _without_speed(saved)
    assert set(results.speed) == set(saved["speed"]) == {"preprocess", "inference", "nms"}
    assert (results.map50, results.map50_95) == (saved["map50"], saved["map50_95"])
    assert (results.precision, results.recall, results.f1) == (saved["mp"], saved["mr"], saved["f1"])
    assert list(results.per_class) == saved["names"] == ["obstacle"]
    row = results.per_class["obstacle"]
    assert row == {
        "precision": saved["per_class_p"][0],
        "recall": saved["per_class_r"][0],
        "ap50": saved["per_class_ap50"][0],
        "ap50_95": saved["per_class_ap50_95"][0],
        "instances": saved["instances"][0],
    }


def test_a_checkpoint_scores_what_uad_val_writes(tmp_path, checkpoint, uad_1cls, capsys):
    results = val(checkpoint, project=tmp_path / "lib", **COMMON)  # data=None: the data it was trained on
    saved = _cli_metrics(tmp_path, checkpoint)
    assert f"on {uad_1cls} (val, 4 images)" in capsys.readouterr().out
    _check_equal(results, saved)
    assert saved["confusion_matrix"][0][1] > 0 and results.n_images == 4  # detections were made and counted
    assert results.protocol == "yolo" and results.coco is None
    assert results.save_dir == tmp_path / "lib" / "exp"
    assert json.loads((results.save_dir / "metrics.json").read_text()) == results.to_dict()  # speeds included


def test_its_onnx_export_scores_what_uad_val_writes(tmp_path, checkpoint, onnx_file, uad_1cls):
    results = val(onnx_file, uad_1cls, project=tmp_path / "lib", workers=0, plots=False)  # imgsz: the file's
    saved = _cli_metrics(tmp_path, onnx_file, "--data", str(uad_1cls))
    _check_equal(results, saved)
    torch_results = val(checkpoint, project=None, **COMMON)
    assert results.map50_95 == pytest.approx(torch_results.map50_95, abs=1e-3)  # the deployment pipeline agrees


def test_an_onnx_file_finds_the_data_it_records_relative_to_its_folder(tmp_path, onnx_file, uad_1cls, monkeypatch):
    monkeypatch.chdir(tmp_path)  # elsewhere: the recorded path is relative to the file's folder, not to here
    results = val(onnx_file, project=None, workers=0, plots=False)
    assert results.n_images == 4


def test_to_dict_round_trips_through_json(tmp_path, checkpoint):
    results = val(checkpoint, project=tmp_path, protocol="both", **COMMON)
    data = json.loads(json.dumps(results.to_dict()))
    assert data == results.to_dict()
    assert ValResults.from_dict(data, table=results.table, save_dir=results.save_dir) == results
    assert dataclasses.replace(ValResults.read(results.save_dir), table=results.table) == results
    assert results.protocol == "both" and set(results.coco) == set(COCO_KEYS) and results.precision is not None
    assert results.coco["map50"] == data["coco"]["map50"]
    results.to_dict()["map50"] = -1.0  # a copy: the results object is not changed through it
    assert results.to_dict()["map50"] == data["map50"]


def test_protocol_coco_has_no_precision_point(tmp_path, checkpoint):
    results = val(checkpoint, project=None, protocol="coco", **COMMON)
    assert results.protocol == "coco" and results.precision is None and results.per_class == {}
    assert results.map50_95 == results.coco["map50_95"] and results.save_dir is None
    assert not (tmp_path / "runs").exists()


def test_a_detection_model_scores_like_its_checkpoint(tmp_path, checkpoint, uad_1cls):
    model = load_model(checkpoint)
    results = val(model, data=uad_1cls, project=None, **COMMON)
    expected = val(checkpoint, project=None, **COMMON)
    assert _without_speed(results.to_dict()) == _without_speed(expected.to_dict())
    assert results.save_dir is None


def test_an_imgsz_off_the_stride_is_rounded_with_a_warning(checkpoint):
    with pytest.warns(UserWarning, match="not a multiple of the model's largest stride 32; using 96"):
        val(checkpoint, imgsz=70, project=None, workers=0, plots=False)


BAD = [
    # (id, model (from the checkpoint and tmp_path), keyword arguments, error type, what the message must name)
    ("missing", lambda c, t: t / "missing.pt", {}, FileNotFoundError, "missing.pt"),
    ("not-a-model", lambda c, t: 42, {}, TypeError, "got int"),
    ("imgsz-16", lambda c, t: c, {"imgsz": 16}, ValueError, "imgsz"),
    ("protocol", lambda c, t: c, {"protocol": "voc"}, ValueError, "'voc'"),
    ("split", lambda c, t: c, {"split": "dev"}, ValueError, "'dev'"),
    ("device", lambda c, t: c, {"device": "gpu0"}, ValueError, "gpu0"),
    ("data-missing", lambda c, t: c, {"data": "nope.yaml"}, FileNotFoundError, "nope.yaml"),
    ("empty-split", lambda c, t: c, {"split": "test"}, ValueError, "split 'test' is empty or missing"),
    ("classes", lambda c, t: c, {"data": "UAD4"}, ClassCountMismatch, "has 4 classes (pole, tree, car, person)"),
]


@pytest.mark.parametrize(("case", "model", "kwargs", "error", "named"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_raises_one_line_and_leaves_no_folder(
    tmp_path, checkpoint, uad_4cls, case, model, kwargs, error, named
):
    kwargs = {k: str(uad_4cls) if v == "UAD4" else v for k, v in kwargs.items()}
    with pytest.raises(error) as info:
        val(model(checkpoint, tmp_path), project=tmp_path / "runs", workers=0, plots=False, **kwargs)
    assert named in str(info.value) and len(str(info.value).splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_its_openvino_ir_scores_what_the_onnx_file_scores(tmp_path, onnx_file, uad_1cls):
    pytest.importorskip("openvino")
    from uadlib.export.openvino import export_openvino

    with contextlib.redirect_stdout(io.StringIO()):
        xml, _ = export_openvino(onnx_file, tmp_path / "model.xml")
    ir = val(xml, uad_1cls, project=None, workers=0, plots=False, backend="openvino")
    onnx = val(onnx_file, uad_1cls, project=None, workers=0, plots=False, backend="onnxruntime")
    assert ir.n_images == onnx.n_images == 4
    # every anchor of this model scores 0.5: which of the tied boxes NMS keeps may differ between the two
    # engines' last bits, so the false-positive counts agree closely rather than exactly
    fp_ir, fp_onnx = ir.to_dict()["confusion_matrix"][0][1], onnx.to_dict()["confusion_matrix"][0][1]
    assert fp_onnx > 0 and abs(fp_ir - fp_onnx) <= 0.1 * fp_onnx
    assert ir.map50_95 == pytest.approx(onnx.map50_95, abs=1e-6)
