"""export_detector: every task and research block, rectangular sizes, metadata, checks, verification."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from onnx import numpy_helper

from uadlib import build_model
from uadlib.export import (
    ExportError,
    VerificationError,
    export_detector,
    read_metadata,
    verify_detector,
)
from uadlib.export.detector import check_imgsz, choose_opset, default_path
from uadlib.export.verify import relative_errors
from uadlib.models import save_checkpoint

STANDARD = {"", "ai.onnx"}
ALL = ["detect", "obb", "v5", "v4", "dyhead"]


def _run(path, x):
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return sess.run(None, {sess.get_inputs()[0].name: x})[0]


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in ("v5", "dyhead") else n for n in ALL]
)  # v5 and the small DyHead (1-2 s each) under -m slow; detect, obb and v4 hold the default run
def test_export_rectangular_standard_ops_metadata_and_parity(name, models, exported, rect):
    report = exported(name)
    model = models(name)
    proto = onnx.load(str(report.path))
    onnx.checker.check_model(proto, full_check=True)
    assert {n.domain for n in proto.graph.node} <= STANDARD
    for node in proto.graph.node:  # every node is an operator of the standard opset it declares
        onnx.defs.get_schema(node.op_type, report.metadata["opset"], "")
    dims = [d.dim_value for d in proto.graph.input[0].type.tensor_type.shape.dim]
    assert dims == [1, 3, *rect]
    meta = read_metadata(report.path)
    assert meta["imgsz"] == list(rect) and meta["precision"] == "fp32"
    assert meta["batch"] == 1 and meta["dynamic"] is False
    assert meta["task"] == model.task and meta["nc"] == model.nc and meta["names"] == list(model.names)
    assert meta["stride"] == [float(s) for s in model.stride]
    assert meta["verification"]["relative_error"]["boxes"] <= 1e-4
    ops = {n.op_type for n in proto.graph.node}
    has_dcn = name in ("v4", "dyhead")
    assert meta["opset"] == (19 if has_dcn else 17)
    assert ("DeformConv" in ops) == has_dcn and "GridSample" not in ops
    # independent re-check on another input
    x = torch.rand(1, 3, *rect, generator=torch.Generator().manual_seed(5))
    fused = copy.deepcopy(model).eval().fuse()
    with torch.no_grad():
        want = fused(x).numpy()
    got = _run(report.path, x.numpy())
    assert max(relative_errors(got, want, model.nc).values()) <= 1e-4


def test_the_callers_model_is_left_alone(models, exported):
    model = models("v4")
    exported("v4")
    assert any(type(m).__name__ == "BatchNorm2d" for m in model.modules())  # not fused in place
    assert all(m.onnx_op == "GridSample" for m in model.modules() if hasattr(m, "onnx_op"))


@pytest.mark.slow  # ~5 s; the default run exports V4 as GridSample in tests/export/test_export_zoo_onnx.py
def test_gridsample_path_below_opset_19(models, exported):
    report = exported("v4", opset=17)
    ops = {n.op_type for n in onnx.load(str(report.path)).graph.node}
    assert "GridSample" in ops and "DeformConv" not in ops
    assert report.metadata["deform_op"] == "GridSample" and report.metadata["opset"] == 17
    assert max(report.verification["relative_error"].values()) <= 1e-4


def test_dynamic_batch(models, exported, rect):
    report = exported("detect", dynamic=True)
    meta = read_metadata(report.path)
    assert meta["dynamic"] is True and meta["batch"] is None
    x = torch.rand(3, 3, *rect)
    assert _run(report.path, x.numpy()).shape[0] == 3


def test_tampered_file_fails_verification(models, exported, tmp_path):
    report = exported("detect")
    verify_detector(report.path, models("detect"))  # the file as written passes
    proto = onnx.load(str(report.path))
    # the class branch's last conv bias: every score changes
    init = next(t for t in proto.graph.initializer if t.name.endswith("cv3.0.2.bias"))
    init.CopyFrom(numpy_helper.from_array(numpy_helper.to_array(init) + 0.5, init.name))
    bad = tmp_path / "tampered.onnx"
    onnx.save(proto, str(bad))
    with pytest.raises(VerificationError, match="scores"):
        verify_detector(bad, models("detect"))


def test_checkpoint_source_and_default_path(tmp_path):
    torch.manual_seed(0)
    weights = tmp_path / "weights" / "best.pt"
    save_checkpoint(weights, build_model("yolov8n.yaml", nc=2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = export_detector(weights, imgsz=64)
    assert path == weights.with_name("best.onnx") and path.is_file()
    assert read_metadata(path)["source"] == "best.pt"


def test_default_paths():
    assert default_path("runs/a/best.pt", "runs/a/best.pt", "fp32").as_posix() == "runs/a/best.onnx"
    assert default_path("runs/a/best.pt", "runs/a/best.pt", "int8").as_posix() == "runs/a/best-int8.onnx"
    assert default_path("uad-yolov8-v4.yaml", "uad-yolov8-v4.yaml", "fp16").as_posix() == "uad-yolov8-v4-fp16.onnx"


def test_imgsz_rounding_and_errors():
    assert check_imgsz(640, 32) == ((640, 640), None)
    assert check_imgsz((480, 640), 32) == ((480, 640), None)
    size, note = check_imgsz((470, 630), 32)
    assert size == (480, 640) and "480x640" in note
    for bad in (0, -32, (1, 2, 3), (480.0, 640), "640", True):
        with pytest.raises(ExportError, match="imgsz"):
            check_imgsz(bad, 32)


def test_opset_choice(models):
    assert choose_opset(models("detect"), None, None) == (17, None)
    assert choose_opset(models("v4"), None, None) == (19, "DeformConv")
    assert choose_opset(models("v4"), 17, None) == (17, "GridSample")
    assert choose_opset(models("v4"), None, "GridSample") == (17, "GridSample")
    with pytest.raises(ExportError, match="too low"):
        choose_opset(models("v4"), 15, None)
    with pytest.raises(ExportError, match="too low"):
        choose_opset(models("v4"), 17, "DeformConv")
    with pytest.raises(ExportError, match="not supported"):
        choose_opset(models("detect"), 99, None)


def test_request_errors(models, tmp_path):
    with pytest.raises(ExportError, match="not found"):
        export_detector(tmp_path / "missing.pt")
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ExportError, match="not a readable"):
        export_detector(tmp_path / "bad.pt")
    with pytest.raises(ExportError, match="calib"):
        export_detector(models("detect"), tmp_path / "x.onnx", imgsz=64, int8=True)
    with pytest.raises(ExportError, match="one of"):
        export_detector(models("detect"), tmp_path / "x.onnx", imgsz=64, int8=True, half=True, calib="x.yaml")
    with pytest.raises(ExportError, match="neither a YAML file nor a zoo name"):
        export_detector("yolov8q.yaml")


def test_half(models, exported):
    for name in ("detect", "v4"):
        report = exported(name, "fp16")
        proto = onnx.load(str(report.path))
        assert report.metadata["precision"] == "fp16"
        assert proto.graph.input[0].type.tensor_type.elem_type == onnx.TensorProto.FLOAT  # float32 input
        assert proto.graph.output[0].type.tensor_type.elem_type == onnx.TensorProto.FLOAT
        kinds = [t.data_type for t in proto.graph.initializer if len(t.dims) == 4]  # conv weights
        assert kinds.count(onnx.TensorProto.FLOAT16) > 0.8 * len(kinds)
        ver = report.verification
        assert ver["tolerance"] == 1e-2 and max(ver["relative_error"].values()) <= 1e-2
        assert report.size_mb < 0.65 * exported(name).size_mb


@pytest.mark.slow
@pytest.mark.parametrize("imgsz", [160, 320])
def test_deformconv_export_of_v4_matches_pytorch(imgsz, tmp_path, perturb):
    torch.manual_seed(0)
    model = perturb(build_model("uad-yolov8-v4.yaml")).eval()
    x = torch.rand(1, 3, imgsz, imgsz)
    with torch.no_grad():
        want = copy.deepcopy(model).fuse()(x).numpy()
    for op in ("DeformConv", "GridSample"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            path = export_detector(model, tmp_path / f"{op}.onnx", imgsz=imgsz, deform_op=op)
        got = _run(path, x.numpy())
        rel = relative_errors(got, want, model.nc)
        assert max(rel.values()) <= 1e-4, (op, rel)
    assert np.abs(want[:, 4:]).max() > 0


def test_the_checkpoints_dataset_record_travels_into_the_file_and_uad_val_uses_it(tmp_path, capsys, monkeypatch):
    """uad-val X.onnx defaults to what the checkpoint was trained on, as uad-val X.pt does (single_cls here);
    the record's paths travel relative to the checkpoint's folder, never absolute."""
    from uadlib.cli.val import main as uad_val
    from uadlib.data.synth import make_uad_dataset
    from uadlib.export import export_detector, read_metadata
    from uadlib.models.checkpoint import save_checkpoint

    data = make_uad_dataset(tmp_path / "ds", n_train=0, n_val=2, imgsz=64, seed=0)  # four classes
    record = {"yaml": str(data), "data": str(data), "single_cls": True, "nc": 1, "names": ["obstacle"]}
    torch.manual_seed(0)
    ckpt = save_checkpoint(tmp_path / "best.pt", build_model("yolov8n.yaml", nc=1), dataset=record)
    onnx_path = export_detector(ckpt, imgsz=64)
    assert read_metadata(onnx_path)["dataset"] == {**record, "yaml": "ds/data.yaml", "data": "ds/data.yaml"}
    monkeypatch.chdir(tmp_path)  # where the relative record resolves (elsewhere: --data)
    rc = uad_val([str(onnx_path), "--project", str(tmp_path / "runs"), "--no-plots"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "as one class" in out  # four labelled classes evaluated as the model's one, not refused


def test_opset_choice_gridsampleconv(models):
    assert choose_opset(models("v4"), None, "GridSampleConv") == (17, "GridSampleConv")
    assert choose_opset(models("v4"), 16, "GridSampleConv") == (16, "GridSampleConv")
    with pytest.raises(ExportError, match="too low"):
        choose_opset(models("v4"), 15, "GridSampleConv")


@pytest.mark.slow  # ~10 s: two V4 exports
def test_gridsampleconv_export_matches_the_deformconv_export(models, exported):
    report = exported("v4", deform_op="GridSampleConv")
    ops = [n.op_type for n in onnx.load(str(report.path)).graph.node]
    assert ops.count("GridSample") == 10 and "DeformConv" not in ops  # V4's ten deformable convs
    assert report.metadata["deform_op"] == "GridSampleConv" and report.metadata["opset"] == 17
    assert max(report.verification["relative_error"].values()) <= 1e-4
    x = np.random.default_rng(3).random((1, 3, 64, 96), dtype=np.float32)
    want = _run(exported("v4").path, x)  # the default DeformConv file
    assert max(relative_errors(_run(report.path, x), want, models("v4").nc).values()) <= 1e-4
