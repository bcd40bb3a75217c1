"""The GridSampleConv export form: one GridSample laid out as an expanded image, then a strided Conv."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uadlib.nn.dcn import ONNX_OPS, ModulatedDeformConv2d, deform_conv2d, onnx_export_op
from uadlib.nn.dcn.geometry import _out_hw, _pair
from uadlib.nn.dcn.grid_sample import _conv_grid_sample_expanded

# (c_in, c_out, h, w, kernel, stride, padding, dilation, groups, offset_groups)
GEOMETRIES = [
    (8, 8, 9, 11, 3, 1, 1, 1, 1, 1),
    (8, 4, 10, 7, 3, 2, 1, 1, 2, 2),
    (6, 6, 8, 8, 3, 1, 2, 2, 1, 3),
    (4, 6, 6, 9, (3, 2), (2, 1), (1, 0), 1, 1, 1),
]


@pytest.mark.parametrize("geo", GEOMETRIES)
@pytest.mark.parametrize("modulated", [True, False])
def test_expanded_form_equals_deform_conv2d(geo, modulated):
    c_in, c_out, h, w, kernel, stride, padding, dilation, groups, og = geo
    kh, kw = _pair(kernel, "kernel", 1)
    s, p, d = _pair(stride, "s", 1), _pair(padding, "p", 0), _pair(dilation, "d", 1)
    ho, wo = _out_hw((h, w), (kh, kw), s, p, d)
    gen = torch.Generator().manual_seed(3)
    x = torch.randn(2, c_in, h, w, generator=gen, dtype=torch.float64)
    offset = 3 * torch.randn(2, 2 * og * kh * kw, ho, wo, generator=gen, dtype=torch.float64)  # many fall outside
    mask = torch.rand(2, og * kh * kw, ho, wo, generator=gen, dtype=torch.float64) if modulated else None
    weight = torch.randn(c_out, c_in // groups, kh, kw, generator=gen, dtype=torch.float64)
    bias = torch.randn(c_out, generator=gen, dtype=torch.float64)
    want = deform_conv2d(x, offset, weight, bias, s, p, d, mask)
    got = _conv_grid_sample_expanded(x, offset, weight, bias, mask, s, p, d, groups, og, (ho, wo))
    assert got.shape == want.shape == (2, c_out, ho, wo)
    torch.testing.assert_close(got, want, atol=1e-12, rtol=0)
    assert want.abs().max() > 1.0


class _Block(torch.nn.Module):
    """A DCNv2 block with offsets of a few pixels predicted from its input."""

    def __init__(self, c: int = 8, offset_groups: int = 1):
        super().__init__()
        self.pred = torch.nn.Conv2d(c, 27 * offset_groups, 3, padding=1)
        self.dcn = ModulatedDeformConv2d(c, c, 3, padding=1, offset_groups=offset_groups, bias=True)
        self.split = 18 * offset_groups
        torch.nn.init.normal_(self.pred.weight, std=0.3)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        p = self.pred(x)
        return self.dcn(x, p[:, : self.split], p[:, self.split :].sigmoid())


@pytest.mark.filterwarnings("ignore::torch.jit.TracerWarning")
@pytest.mark.parametrize("offset_groups", [1, 2])
def test_gridsampleconv_onnx_graph_and_onnxruntime_parity(tmp_path, offset_groups):
    onnx = pytest.importorskip("onnx")
    ort = pytest.importorskip("onnxruntime")
    torch.manual_seed(4)
    model = _Block(8, offset_groups).eval()
    x = torch.randn(1, 8, 12, 10)
    path = tmp_path / "dcn.onnx"
    with onnx_export_op(model, "GridSampleConv") as switched:
        assert switched == 1 and model.dcn.onnx_op == "GridSampleConv"
        opset = max(ONNX_OPS["GridSampleConv"], 17)
        torch.onnx.export(model, (x,), str(path), dynamo=False, opset_version=opset, input_names=["x"])
    assert model.dcn.onnx_op == "GridSample"  # restored
    nodes = onnx.load(str(path)).graph.node
    ops = [n.op_type for n in nodes]
    for op in set(ops):
        onnx.defs.get_schema(op, opset, "")  # standard operators only
    # one GridSample, and the reduction is a Conv (the predictor's and the deformable one), no MatMul
    assert ops.count("GridSample") == 1 and ops.count("Conv") == 2
    assert "MatMul" not in ops and "DeformConv" not in ops
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = session.run(None, {"x": x.numpy()})[0]
    with torch.no_grad():
        want = model(x).numpy()
    np.testing.assert_allclose(got, want, atol=1e-4, rtol=0)
    assert np.abs(want).max() > 0.1


@pytest.mark.slow  # 15-35 s: two exports of the shipped V4
def test_trained_v4_gridsampleconv_matches_deformconv_in_onnxruntime(tmp_path):
    """The shipped V4 (real, learned offsets): both files agree within 1e-4 of the output's scale."""
    import warnings
    from pathlib import Path

    ort = pytest.importorskip("onnxruntime")
    from uadlib.export import export_detector

    weights = Path(__file__).resolve().parents[2] / "weights" / "uad-yolov8-flight.pt"
    if not weights.is_file():
        pytest.skip(f"{weights} is not there")
    x = np.random.default_rng(2).random((1, 3, 96, 128), dtype=np.float32)
    outs = {}
    for op in ("DeformConv", "GridSampleConv"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            path = export_detector(str(weights), tmp_path / f"{op}.onnx", imgsz=(96, 128), deform_op=op)
        session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        outs[op] = session.run(None, {session.get_inputs()[0].name: x})[0]
    want, got = outs["DeformConv"], outs["GridSampleConv"]
    assert np.abs(got - want).max() <= 1e-4 * np.abs(want).max()
    assert np.abs(want[:, 4:]).max() > 1e-3  # the class scores are not all zero (a real model)
