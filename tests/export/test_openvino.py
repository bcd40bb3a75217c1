"""OpenVINO IR export: every zoo model's verified ONNX file converts to an IR with the same metadata, and OpenVINO
at fp32 reproduces onnxruntime within 1e-4 relative (untrained weights, 64 px); the Detector reads the IR;
``uad-export --format openvino`` writes it."""

import warnings

import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.cli.export import main as uad_export
from uadlib.export import export_detector, read_metadata
from uadlib.models.zoo import zoo_files
from uadlib.runtime import Detector
from uadlib.runtime.backends import openvino_installed

from .conftest import perturb_offsets

pytestmark = pytest.mark.skipif(not openvino_installed(), reason="openvino is not installed")

# The whole zoo runs with -m slow; the default run converts the session's yolov8n and V4 (DeformConv) exports.
ZOO = [pytest.param(f, marks=pytest.mark.slow) for f in zoo_files()]


def _relative(got: np.ndarray, want: np.ndarray, nc: int) -> float:
    groups = [slice(0, 4), slice(4, 4 + nc), slice(4 + nc, None)]
    return max(
        float(np.abs(got[:, g] - want[:, g]).max() / max(np.abs(want[:, g]).max(), 1.0))
        for g in groups
        if want[:, g].size
    )


def check_ir(onnx_path, xml_path=None) -> None:
    """IR beside the file, the same metadata, OpenVINO fp32 within 1e-4 relative of onnxruntime (probe and fresh)."""
    from uadlib.export.openvino import export_openvino, read_ir_metadata

    xml, record = export_openvino(onnx_path, xml_path)
    assert xml == (xml_path or onnx_path.with_suffix(".xml")) and xml.with_suffix(".bin").is_file()
    assert record["tolerance"] == 1e-4 and max(record["relative_error"].values()) <= 1e-4
    meta, ir_meta = read_metadata(onnx_path), read_ir_metadata(xml)
    assert {k: v for k, v in ir_meta.items() if k != "openvino"} == meta
    assert ir_meta["openvino"]["relative_error"] == record["relative_error"]
    ort, ov = Detector(onnx_path, threads=1), Detector(xml, threads=1)
    assert (ov.backend, ov.precision, ov.names, ov.imgsz) == ("openvino", "fp32", ort.names, ort.imgsz)
    x = np.random.default_rng(1).random((1, 3, *ort.imgsz), dtype=np.float32)  # not the probe of the export
    if not meta["end2end"]:
        assert _relative(ov.forward(x), ort.forward(x), ort.nc) <= 1e-4


@pytest.mark.parametrize("case", ["detect", "v4"])
def test_the_ir_of_yolov8n_and_v4_matches_onnxruntime_at_fp32(case, exported, tmp_path):
    check_ir(exported(case).path, tmp_path / f"{case}.xml")


@pytest.mark.parametrize("file", ZOO)
def test_zoo_ir_matches_onnxruntime_at_fp32(file, tmp_path):
    torch.manual_seed(0)
    model = perturb_offsets(build_model(file)).eval()  # offsets off the grid where there are deformable convs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_ir(export_detector(model, tmp_path / "m.onnx", imgsz=64))


def test_the_ir_of_a_file_without_uadlib_metadata_is_refused(tmp_path):
    from uadlib.export import export_onnx
    from uadlib.export.openvino import export_openvino

    path = export_onnx(build_model("yolov8n.yaml", nc=1).eval(), torch.zeros(1, 3, 64, 64), tmp_path / "bare.onnx")
    with pytest.raises(ValueError, match="no uadlib detector metadata"):
        export_openvino(path)
    with pytest.raises(ValueError, match=r"NAME\.xml"):
        export_openvino(path, tmp_path / "x.ir")


def test_uad_export_format_openvino_writes_the_verified_ir(tmp_path, capsys):
    out = tmp_path / "v8.onnx"
    assert uad_export(["yolov8n.yaml", "--nc", "2", "--imgsz", "64", "--out", str(out), "--format", "openvino"]) == 0
    text = capsys.readouterr().out
    assert out.is_file() and out.with_suffix(".xml").is_file() and out.with_suffix(".bin").is_file()
    assert "OpenVINO IR" in text and "OpenVINO vs onnxruntime" in text and f"saved to {out.with_suffix('.xml')}" in text
    assert (
        Detector(out.with_suffix(".xml")).names == ["class0", "class1"]
        or len(Detector(out.with_suffix(".xml")).names) == 2
    )


def test_uad_export_format_openvino_names_the_extra_when_it_is_missing(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "openvino" else real(name, *a))
    assert uad_export(["yolov8n.yaml", "--imgsz", "64", "--out", str(tmp_path / "m.onnx"), "--format", "openvino"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "uadlib[openvino]" in err
    assert not (tmp_path / "m.onnx").exists()
