"""A checkpoint validates on the data and class setting it was trained with; mismatched class counts are refused."""

from __future__ import annotations

import json

import pytest
import torch

from uadlib.cli.val import main as val_main
from uadlib.data import YOLODataset, build_dataloader, load_dataset_yaml
from uadlib.engine import train
from uadlib.engine.data_setup import eval_dataset
from uadlib.engine.validator import ClassCountMismatch, validate
from uadlib.models import build_model, read_checkpoint, save_checkpoint
from uadlib.models.checkpoint import atomic_save

from .conftest import tiny_model_config


def _cfg(data, tmp_path, **kw):
    cfg = {
        "model": tiny_model_config(),
        "data": str(data),
        "imgsz": 64,
        "epochs": 1,
        "batch": 4,
        "nbs": 4,
        "workers": 0,
        "project": str(tmp_path / "runs"),
        "progress": False,
        "verbose": False,
        "plots": False,
        "warmup_epochs": 0.0,
        "val": False,
    }
    cfg.update(kw)
    return cfg


@pytest.fixture(scope="module")
def single_cls_run(uad_4cls, tmp_path_factory):
    """A tiny model trained with single_cls on the 4-class scenes (as paper 000 trains)."""
    tmp = tmp_path_factory.mktemp("single_cls_run")
    return train(_cfg(uad_4cls, tmp, single_cls=True))


def _val(ckpt, tmp_path, *extra):
    return val_main(
        [
            str(ckpt),
            "--imgsz",
            "64",
            "--batch",
            "4",
            "--workers",
            "0",
            "--project",
            str(tmp_path / "val"),
            "--no-plots",
            *extra,
        ]
    )


def test_the_checkpoint_records_its_training_data_and_single_cls(single_cls_run, uad_4cls):
    ckpt = read_checkpoint(single_cls_run / "weights" / "best.pt")
    rec = ckpt["dataset"]
    assert rec["single_cls"] is True and rec["nc"] == 1 and rec["names"] == ["obstacle"]
    assert rec["data"] == str(uad_4cls) and rec["yaml"] == str(uad_4cls.resolve())
    assert ckpt["train_args"]["single_cls"] is True  # the config as given, as before
    assert torch.load(single_cls_run / "weights" / "best.pt", weights_only=True)["dataset"] == rec  # plain data


def test_uad_val_defaults_to_the_checkpoints_data_and_single_cls(single_cls_run, uad_4cls, tmp_path, capsys):
    assert _val(single_cls_run / "weights" / "best.pt", tmp_path) == 0
    out = capsys.readouterr().out
    assert str(uad_4cls.resolve()) in out and "as one class" in out
    metrics = json.loads((tmp_path / "val" / "exp" / "metrics.json").read_text())
    assert 0.0 <= metrics["map50"] <= 1.0 and metrics["n_images"] == 4


def test_a_checkpoint_without_the_record_falls_back_on_its_train_args(single_cls_run, tmp_path, capsys):
    ckpt = read_checkpoint(single_cls_run / "weights" / "best.pt")
    del ckpt["dataset"]  # written before checkpoints recorded it
    old = atomic_save(ckpt, tmp_path / "old.pt")
    assert _val(old, tmp_path) == 0
    assert "as one class" in capsys.readouterr().out


def test_an_explicit_flag_overrides_the_checkpoint_and_a_class_mismatch_is_refused(
    single_cls_run, uad_4cls, tmp_path, capsys
):
    best = single_cls_run / "weights" / "best.pt"
    assert _val(best, tmp_path, "--no-single-cls") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("uad-val: ")
    assert "predicts 1 class but" in err and "has 4 classes (pole, tree, car, person)" in err
    assert "--single-cls" in err and not (tmp_path / "val").exists()  # refused before any evaluation
    assert _val(best, tmp_path, "--data", str(uad_4cls), "--single-cls") == 0


def test_a_dataset_with_another_class_count_is_refused(uad_4cls, uad_1cls, tiny_model, tmp_path, capsys):
    two = save_checkpoint(tmp_path / "two.pt", build_model(tiny_model(), nc=2))  # no training record
    assert _val(two, tmp_path, "--data", str(uad_4cls)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "predicts 2 classes but" in err and "has 4 classes" in err
    assert _val(two, tmp_path, "--data", str(uad_1cls)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "predicts 2 classes but" in err and "has 1 class (obstacle)" in err
    # single-class evaluation fits any model: its predictions count as one class
    assert _val(two, tmp_path, "--data", str(uad_4cls), "--single-cls") == 0


def test_the_validator_refuses_names_of_another_count_unless_single_cls(uad_4cls, tiny_model):
    d = load_dataset_yaml(uad_4cls)
    loader = build_dataloader(YOLODataset(d["val"], imgsz=64, nc=4, verbose=False), 4, workers=0, shuffle=False)
    model = build_model(tiny_model(), nc=1).eval()
    with pytest.raises(ClassCountMismatch, match="the model predicts 1 class but the data has 4 classes") as e:
        validate(model, loader, names=d["names"], verbose=False)
    assert (e.value.model_nc, e.value.data_nc) == (1, 4)
    collapsed = build_dataloader(
        YOLODataset(d["val"], imgsz=64, single_cls=True, verbose=False), 4, workers=0, shuffle=False
    )
    r = validate(build_model(tiny_model(), nc=4).eval(), collapsed, names=["obstacle"], single_cls=True, verbose=False)
    assert r["n_images"] == 4 and len(r["per_class_ap50"]) == 1
    four = build_dataloader(YOLODataset(d["val"], imgsz=64, nc=4, verbose=False), 4, workers=0, shuffle=False)
    r4 = validate(build_model(tiny_model(), nc=4).eval(), four, single_cls=True, verbose=False)  # 4-class labels
    assert r4["instances"].sum() == r["instances"].sum() > 0 and len(r4["per_class_ap50"]) == 1


def test_eval_dataset_resolution(single_cls_run, uad_4cls, uad_1cls):
    rec = read_checkpoint(single_cls_run / "weights" / "best.pt")["dataset"]
    d = eval_dataset(None, None, rec)
    assert d["yaml_file"] == uad_4cls.resolve() and d["single_cls"] and d["names"] == ["obstacle"] and d["nc"] == 1
    d = eval_dataset(None, False, rec)
    assert not d["single_cls"] and d["nc"] == 4
    d = eval_dataset(str(uad_1cls), None, rec)  # another data set keeps the checkpoint's class setting
    assert d["yaml_file"] == uad_1cls.resolve() and d["single_cls"] and d["nc"] == 1
    gone = {**rec, "yaml": str(uad_4cls.parent / "moved.yaml")}  # the resolved YAML moved: the config's value
    assert eval_dataset(None, None, gone)["yaml_file"] == uad_4cls.resolve()
