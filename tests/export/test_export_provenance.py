"""uad-export copies the checkpoint's provenance and dataset record into the ONNX metadata, without the
absolute paths of the training machine, and adds the versions of the export itself."""

from __future__ import annotations

import warnings

import onnx
import torch

from uadlib import build_model
from uadlib.core.provenance import absolute_paths, uadlib_version
from uadlib.export import export_detector
from uadlib.export.onnx import read_metadata
from uadlib.models import resolve_config, save_checkpoint


def _tiny():
    cfg, _ = resolve_config("yolov8.yaml")
    cfg["scales"] = {"t": [0.33, 0.0625, 1024]}
    cfg["scale"] = "t"
    torch.manual_seed(0)
    return build_model(cfg, nc=2)


def test_export_metadata_carries_portable_provenance(tmp_path):
    run = tmp_path / "runs" / "exp"
    (run / "weights").mkdir(parents=True)
    (run / "args.yaml").write_text("epochs: 1\n")  # what makes the folder a trainer's run
    data = tmp_path / "sets" / "mine.yaml"
    ckpt = save_checkpoint(
        run / "weights" / "best.pt",
        _tiny(),
        epoch=0,
        train_args={"data": str(data), "project": str(tmp_path / "runs")},
        dataset={"yaml": str(data), "data": str(data), "single_cls": False, "nc": 2, "names": ["a", "b"]},
        provenance={"uadlib": "0.0.9", "torch": "2.9.0", "git": {"commit": "ab" * 20}, "dataset": str(data)},
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meta = read_metadata(export_detector(ckpt, imgsz=32))
    assert absolute_paths(meta) == []
    assert meta["dataset"]["yaml"] == meta["dataset"]["data"] == "../../sets/mine.yaml"  # relative to the run
    prov = meta["provenance"]
    assert (
        prov["uadlib"] == uadlib_version() and prov["torch"] == torch.__version__ and prov["onnx"] == onnx.__version__
    )
    assert prov["checkpoint"] == {
        "uadlib": "0.0.9",
        "torch": "2.9.0",
        "git": {"commit": "ab" * 20},
        "dataset": "../../sets/mine.yaml",
    }


def test_a_model_without_a_checkpoint_records_the_export_versions_only(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meta = read_metadata(export_detector(_tiny(), tmp_path / "m.onnx", imgsz=32))
    assert "checkpoint" not in meta["provenance"] and "dataset" not in meta
    assert meta["provenance"]["uadlib"] == uadlib_version()
