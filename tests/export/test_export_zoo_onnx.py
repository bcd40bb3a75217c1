"""Every zoo config exports to ONNX with standard operators and matches PyTorch in onnxruntime."""

import onnx
import pytest
import torch

from uadlib import build_model
from uadlib.export import export_onnx, verify_onnx
from uadlib.models.zoo import zoo_files

# The default run exports the papers' models (YOLOv8n, and those with blocks of their own: Base, V1 and V4 of
# paper 000, YOLOv8n-OBB and +CBAM of paper 004, YOLOv5s and its CBAMC3/GELU variant); the comparison zoo
# (2-5 s each), V2 and V3 (which share their deformable blocks with V4 and their layouts with Base and V1)
# and the full-size DyHead tower (~12 s; test_export_detector.py exports a small one by default) run with
# -m slow.
DEFAULT = {"yolov8.yaml", "uad-yolov8-base.yaml", "uad-yolov8-v1.yaml", "uad-yolov8-v4.yaml", "yolov8-obb.yaml"}
DEFAULT |= {"yolov8n-obb-cbam.yaml", "yolov5.yaml", "yolov5s-cbamc3-gelu.yaml"}
ZOO = [f if f in DEFAULT else pytest.param(f, marks=pytest.mark.slow) for f in zoo_files()]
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
