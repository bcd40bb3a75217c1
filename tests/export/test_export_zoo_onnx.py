"""Every zoo config exports to ONNX with standard operators and matches PyTorch in onnxruntime."""

import onnx
import pytest
import torch

from uadlib import build_model
from uadlib.export import export_onnx, verify_onnx
from uadlib.models.zoo import zoo_files

# The full-size DyHead tower takes ~12 s to trace; the default run exports a small DyHead instead
# (test_export_detector.py), and the full one runs with -m slow. V2 and V3 (~4 s each) share their
# deformable blocks with V4 and their layouts with Base and V1, which the default run exports.
LONG = {"yolov8n-obb-cbam-dyhead.yaml", "yolov8n-obb-dyhead.yaml", "yolov9t.yaml", "gold-yolo-n.yaml"}
LONG |= {"uad-yolov8-v2.yaml", "uad-yolov8-v3.yaml"}
ZOO = [pytest.param(f, marks=pytest.mark.slow) if f in LONG else f for f in zoo_files()]
STANDARD_DOMAINS = {"", "ai.onnx"}


@pytest.mark.parametrize("file", ZOO)
def test_zoo_config_onnx_round_trip(file, tmp_path):
    torch.manual_seed(0)
    model = build_model(file, nc=2).eval()  # a base file with scales builds its first scale
    x = torch.rand(1, 3, 64, 64)
    path = export_onnx(model, x, tmp_path / "model.onnx")
    graph = onnx.load(str(path)).graph
    assert {n.domain for n in graph.node} <= STANDARD_DOMAINS
    worst = verify_onnx(path, model, x, atol=1e-3)  # boxes are in pixels (0-64), scores in [0, 1]
    assert worst <= 1e-3
