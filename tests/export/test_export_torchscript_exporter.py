"""The export runs torch's TorchScript-based ONNX exporter (``dynamo=False``, docs/export.md "The exporter").

These tests fail the day torch drops that exporter or the custom-op symbolic registration the
deformable conv's ``DeformConv`` form relies on; the message says what to do.
"""

from __future__ import annotations

import inspect

import pytest
import torch
from torch import nn

from uadlib.export.onnx import export_onnx, verify_onnx

WHAT_TO_DO = (
    "torch's TorchScript ONNX exporter (torch.onnx.export(..., dynamo=False)) is gone or broken: "
    "uadlib.export.onnx.export_onnx needs the torch.export-based exporter (dynamo=True, package onnxscript), "
    "which needs an onnxscript translation of uadlib::onnx_deform_conv2d (custom_translation_table) and opset >= 18; "
    "see docs/export.md, 'The exporter'"
)


def test_torch_still_accepts_dynamo_false():
    params = inspect.signature(torch.onnx.export).parameters
    assert "dynamo" in params, WHAT_TO_DO
    assert hasattr(torch.onnx, "register_custom_op_symbolic"), WHAT_TO_DO


def test_a_tiny_model_exports_with_the_torchscript_exporter(tmp_path):
    model = nn.Sequential(nn.Conv2d(3, 4, 3, padding=1), nn.SiLU(), nn.Conv2d(4, 2, 1)).eval()
    x = torch.rand(1, 3, 8, 8)
    try:
        path = export_onnx(model, x, tmp_path / "tiny.onnx", metadata={"k": [1, 2]})
    except Exception as e:  # the exporter itself failed: not a uadlib bug
        pytest.fail(f"{WHAT_TO_DO} ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})")
    assert verify_onnx(path, model, x) < 1e-5


def test_the_deformconv_symbolic_still_exports(tmp_path):
    """The standard DeformConv form goes through a TorchScript-only symbolic (register_custom_op_symbolic)."""
    import onnx

    from uadlib.nn.dcn import ModulatedDeformConv2d, onnx_export_op

    class Block(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.offset = nn.Conv2d(4, 27, 3, padding=1)
            self.dcn = ModulatedDeformConv2d(4, 6, 3, padding=1)

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            o = self.offset(x)
            return self.dcn(x, o[:, :18], o[:, 18:].sigmoid())

    torch.manual_seed(0)
    block = Block().eval()
    x = torch.rand(1, 4, 10, 12)
    try:
        with onnx_export_op(block, "DeformConv"):
            path = export_onnx(block, x, tmp_path / "dcn.onnx", opset=19)
    except Exception as e:
        pytest.fail(f"{WHAT_TO_DO} ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})")
    ops = {n.op_type for n in onnx.load(str(path)).graph.node}
    assert "DeformConv" in ops, WHAT_TO_DO
    assert verify_onnx(path, block, x, atol=1e-4) < 1e-4
