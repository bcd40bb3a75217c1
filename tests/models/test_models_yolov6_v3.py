"""The original YOLOv6-N of release 3.0 (``yolov6n-3.0.yaml``): counts against paper 000 Table 2, the
BiC block against a naive reference, layout, fusing, gradients, ONNX export and training."""

from __future__ import annotations

import copy
import csv

import onnx
import onnxruntime as ort
import pytest
import torch
import torch.nn.functional as F

from tests.engine.test_engine_train_learns import learning_run
from tests.models.test_models_fuse import fuse_error, parameters_without_gradient, randomise_bn
from uadlib import build_model
from uadlib.engine.criterion import loss_class
from uadlib.export import export_detector, read_metadata
from uadlib.losses import DetectionLoss
from uadlib.models.zoo import resolve_config
from uadlib.nn import Conv, EffiDeHead, RepBlock, RepVGGBlock
from uadlib.nn.v6_rep import BiC
from uadlib.profile import count_params

NAME = "yolov6n-3.0.yaml"
STANDARD_DOMAINS = {"", "ai.onnx"}
PAPER_PARAMS = 4.63e6  # paper 000 Table 2, YOLOv6n at nc=1 (11.3 GFLOPs)
# (training form, fused) parameter counts of the zoo config (17-bin DFL head) and the fused count with
# the authors' deployed N head (plain distances, reg_max 1), per class count
COUNTS = {1: (5054848, 4643552, 4629007), 80: (5072781, 4661485, 4646940)}


def deployed_head_config() -> dict:
    """The zoo config with the authors' deployed N head: 4 box channels (no DFL bins)."""
    cfg, _ = resolve_config(NAME)
    nc_arg, _, kwargs = cfg["head"][-1][3]
    cfg["head"][-1][3] = [nc_arg, 1, kwargs]
    return cfg


@pytest.mark.parametrize("nc", sorted(COUNTS))
def test_parameter_counts_training_form_and_fused(nc):
    trained, fused, deployed = COUNTS[nc]
    model = build_model(NAME, nc=nc).eval()
    assert count_params(model) == trained
    assert count_params(model.fuse()) == fused
    assert count_params(build_model(deployed_head_config(), nc=nc).eval().fuse()) == deployed
    if nc == 1:  # paper 000 counts the deployed network: within 1 % with either head
        assert abs(deployed / PAPER_PARAMS - 1) < 1e-3
        assert abs(fused / PAPER_PARAMS - 1) < 1e-2


def test_layout_blocks_widths_and_strides():
    model = build_model(NAME, nc=1)
    layers = model.model
    n_rep = sum(isinstance(m, RepVGGBlock) for m in model.modules())
    # backbone: stem, 4 down-sampling blocks, RepBlocks of 2/4/6/2; neck: four RepBlocks of 4
    assert n_rep == 5 + (2 + 4 + 6 + 2) + 4 * 4
    stages = [layers[i] for i in (2, 4, 6, 8, 12, 15, 18, 21)]
    assert all(isinstance(m, RepBlock) for m in stages)
    assert [len(m.block) + 1 for m in stages] == [2, 4, 6, 2, 4, 4, 4, 4]
    # identity branches exactly where C_in == C_out and stride 1: every block but the five stride-2 ones
    # (each RepBlock's first block keeps it, its input already has the output width)
    no_identity = [m for m in model.modules() if isinstance(m, RepVGGBlock) and m.bn is None]
    assert len(no_identity) == 5
    assert [type(layers[i]).__name__ for i in (9, 11, 14)] == ["SimCSPSPPF", "BiC", "BiC"]
    head = model.head
    assert isinstance(head, EffiDeHead) and head.reg_max == 17
    assert [s.conv.in_channels for s in head.stems] == [32, 64, 128]
    assert model.stride.tolist() == [8.0, 16.0, 32.0]
    model.train()
    maps = model(torch.rand(2, 3, 64, 64))
    assert [tuple(m.shape) for m in maps] == [(2, 69, 8, 8), (2, 69, 4, 4), (2, 69, 2, 2)]
    with torch.no_grad():
        assert model.eval()(torch.rand(2, 3, 64, 64)).shape == (2, 5, 64 + 16 + 4)
    assert loss_class(model) is DetectionLoss


def test_activations_relu_in_backbone_and_neck_silu_in_head():
    model = build_model(NAME, nc=1)
    layers = model.model
    assert type(layers[0].act).__name__ == "ReLU"  # RepVGG stem
    assert type(layers[9].cv7.act).__name__ == "ReLU"  # SimCSPSPPF
    assert type(layers[11].cv3.act).__name__ == "ReLU"  # BiC
    assert type(layers[16].act).__name__ == "ReLU"  # neck down-sampling Conv
    assert {type(m.act).__name__ for m in model.head.modules() if isinstance(m, Conv)} == {"SiLU"}


def test_bic_matches_a_naive_reference_and_a_hand_count():
    torch.manual_seed(0)
    c_up, c_this, c_low = 8, 12, 6
    block = BiC(c_up, c_this, c_low).eval()
    randomise_bn(block)
    # hand count: transposed 2x2 conv with bias, three 1x1 Convs and one 3x3 Conv, each with BN (2 per channel)
    hand = (c_up * c_up * 4 + c_up) + (c_this * c_up + 2 * c_up) + (c_low * c_up + 2 * c_up)
    hand += (9 * c_up * c_up + 2 * c_up) + (3 * c_up * c_up + 2 * c_up)
    assert count_params(block) == hand
    upper, this, lower = torch.randn(2, c_up, 4, 5), torch.randn(2, c_this, 8, 10), torch.randn(2, c_low, 16, 20)

    def conv_bn_relu(conv: Conv, x: torch.Tensor) -> torch.Tensor:
        bn = conv.bn
        assert isinstance(bn, torch.nn.BatchNorm2d)
        y = F.conv2d(x, conv.conv.weight, None, conv.conv.stride, conv.conv.padding)
        y = (y - bn.running_mean[:, None, None]) / torch.sqrt(bn.running_var[:, None, None] + bn.eps)
        return torch.relu(y * bn.weight[:, None, None] + bn.bias[:, None, None])

    with torch.no_grad():
        up = F.conv_transpose2d(upper, block.upsample.weight, block.upsample.bias, stride=2)
        down = conv_bn_relu(block.downsample, conv_bn_relu(block.cv2, lower))
        want = conv_bn_relu(block.cv3, torch.cat((up, conv_bn_relu(block.cv1, this), down), 1))
        got = block([upper, this, lower])
    assert got.shape == (2, c_up, 8, 10)
    assert torch.allclose(got, want, atol=1e-5)
    with pytest.raises(ValueError, match="scale"):
        BiC(8, 8, 8, scale=0)


def test_deployed_head_decodes_plain_distances():
    """reg_max 1: the four box channels are the l, t, r, b distances in strides (no DFL)."""
    model = build_model(deployed_head_config(), nc=1).eval()
    head = model.head
    assert head.no == 4 + 1 and isinstance(head.dfl, torch.nn.Identity)
    for pred in head.reg_preds:  # every anchor predicts distances (1, 2, 3, 4)
        torch.nn.init.zeros_(pred.weight)
        pred.bias.data = torch.tensor([1.0, 2.0, 3.0, 4.0])
    with torch.no_grad():
        out = model(torch.rand(1, 3, 64, 64))
    # first anchor of P3: centre (0.5, 0.5) x 8 px; box x1 = (0.5 - 1) 8, x2 = (0.5 + 3) 8, y1 = (0.5 - 2) 8, ...
    x1, y1, x2, y2 = (0.5 - 1) * 8, (0.5 - 2) * 8, (0.5 + 3) * 8, (0.5 + 4) * 8
    want = torch.tensor([(x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1])
    assert torch.allclose(out[0, :4, 0], want)
    # first anchor of P5 (stride 32)
    assert torch.allclose(out[0, 2:4, 64 + 16], torch.tensor([4.0 * 32, 6.0 * 32]))


def test_every_parameter_gets_a_gradient():
    torch.manual_seed(0)
    assert parameters_without_gradient(build_model(NAME, nc=2)) == []


@pytest.mark.parametrize("deployed", [False, True], ids=["dfl-head", "deployed-head"])
def test_fuse_keeps_outputs(deployed):
    torch.manual_seed(0)
    model = build_model(deployed_head_config() if deployed else NAME, nc=2).eval()
    randomise_bn(model)
    assert fuse_error(model) <= 1e-4
    reps = [m for m in model.modules() if isinstance(m, RepVGGBlock)]
    assert reps and all(m.conv is not None and m.conv.kernel_size == (3, 3) for m in reps)  # one 3x3 each


@pytest.mark.slow  # the default run exports the model unfused (tests/export/test_export_zoo_onnx.py)
def test_export_detector_standard_operators_and_parity(tmp_path):
    torch.manual_seed(0)
    model = build_model(NAME, nc=1).eval()
    randomise_bn(model)
    path = export_detector(model, tmp_path / "yolov6n-3.0.onnx", imgsz=64)
    proto = onnx.load(str(path))
    assert {n.domain for n in proto.graph.node} <= STANDARD_DOMAINS
    assert "ConvTranspose" in {n.op_type for n in proto.graph.node}  # BiC's learned up-sampling
    meta = read_metadata(path)
    assert meta["imgsz"] == [64, 64] and meta["nc"] == 1
    assert meta["verification"]["relative_error"]["boxes"] <= 1e-4
    x = torch.rand(1, 3, 64, 64, generator=torch.Generator().manual_seed(3))
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = torch.from_numpy(sess.run(None, {sess.get_inputs()[0].name: x.numpy()})[0])
    with torch.no_grad():
        want = copy.deepcopy(model).fuse()(x)
    scale = torch.ones(want.shape[1], 1)
    scale[:4] = 64.0
    assert ((got - want).abs() / scale).max() <= 1e-4


@pytest.mark.slow  # ~30-60 s on 2 shared cores at one thread
def test_it_learns(tmp_path):
    """15 one-step epochs on four fixed scenes (tests/engine's learning_run): the box loss falls by a fifth."""
    epochs = 15
    run, _ = learning_run(NAME, tmp_path, epochs)
    with open(run / "results.csv", newline="") as f:
        boxes = [float(r["train/box_loss"]) for r in csv.DictReader(f)]
    assert len(boxes) == epochs
    assert boxes[-1] < 0.8 * boxes[0], boxes
