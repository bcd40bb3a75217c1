"""YOLOv7-tiny and Gold-YOLO-N: counts against paper 000 Table 2, layout, fusing, gradients, ONNX
export, training and validation."""

from __future__ import annotations

import copy
import csv

import onnx
import onnxruntime as ort
import pytest
import torch

from tests.engine.test_engine_train_learns import learning_run, write_scenes
from tests.models.test_models_fuse import fuse_error, parameters_without_gradient, randomise_bn
from uadlib import build_model
from uadlib.data import YOLODataset, build_dataloader
from uadlib.engine import validate
from uadlib.engine.criterion import build_criterion, loss_class
from uadlib.export import export_onnx
from uadlib.losses import AnchorLoss, DetectionLoss
from uadlib.models import load_model
from uadlib.models.zoo import resolve_config
from uadlib.nn import EffiDeHead, IDetect, RepVGGBlock
from uadlib.profile import count_flops_all, count_flops_conv_modules, count_params

MODELS = ["yolov7-tiny.yaml", "gold-yolo-n.yaml"]
STANDARD_DOMAINS = {"", "ai.onnx"}
STEPS = 40
# paper 000 Table 2 (nc=1): parameters and GFLOPs at 640 px
PAPER = {"yolov7-tiny.yaml": (6.01e6, 13.1), "gold-yolo-n.yaml": (5.61e6, 12.1)}


def test_yolov7_tiny_is_paper_000s_count_and_the_authors_layout():
    model = build_model("yolov7-tiny.yaml", nc=1).eval()
    params = count_params(model)
    assert params == 6014988
    assert abs(params / PAPER["yolov7-tiny.yaml"][0] - 1) < 0.01
    assert count_flops_conv_modules(model) == pytest.approx(PAPER["yolov7-tiny.yaml"][1], rel=0.01)
    assert len(model.model) == 78 and isinstance(model.head, IDetect)
    keys = set(model.state_dict())
    for k in (
        "model.0.conv.weight",
        "model.7.bn.running_var",
        "model.28.conv.weight",
        "model.37.conv.weight",
        "model.76.conv.weight",
        "model.77.m.2.weight",
        "model.77.ia.0.implicit",
        "model.77.im.2.implicit",
        "model.77.anchors",
    ):
        assert k in keys, k
    # LeakyReLU(0.1) in every Conv, from the file's activation key
    acts = {
        type(m.act).__name__ + str(getattr(m.act, "negative_slope", "")) for m in model.modules() if hasattr(m, "bn")
    }
    assert acts == {"LeakyReLU0.1"}
    assert count_params(model.fuse()) == 6006646  # the implicit layers fold into the predictors
    assert count_params(build_model("yolov7-tiny.yaml", nc=80).fuse()) == 6219709


def test_gold_yolo_n_is_paper_000s_count_once_re_parameterised():
    """Paper 000's 5.61 M (and the authors' 5.6 M) count the deployed network: RepVGG branches merged."""
    model = build_model("gold-yolo-n.yaml", nc=1).eval()
    assert count_params(model) == 6059168
    assert isinstance(model.head, EffiDeHead) and model.head.reg_max == 17
    n_rep = sum(isinstance(m, RepVGGBlock) for m in model.modules())
    assert n_rep == 1 + 1 + 2 + 1 + 4 + 1 + 6 + 1 + 2 + 3 + 4 * 4  # backbone, low IFM, four neck RepBlocks
    model.fuse()
    fused = count_params(model)
    assert fused == 5615648
    assert abs(fused / PAPER["gold-yolo-n.yaml"][0] - 1) < 0.05
    assert count_flops_all(model)["gflops"] == pytest.approx(PAPER["gold-yolo-n.yaml"][1], rel=0.01)
    # the authors' deployed N head regresses plain distances (4 box channels, no DFL bins)
    cfg, _ = resolve_config("gold-yolo-n.yaml")
    cfg["head"][-1][3] = ["nc", 1]
    assert count_params(build_model(cfg, nc=1).fuse()) == 5601103


def test_activations_per_block_in_gold_yolo():
    model = build_model("gold-yolo-n.yaml", nc=1)
    layers = model.model
    assert type(layers[0].act).__name__ == "ReLU"  # RepVGG stem
    assert type(layers[11].cv1.act).__name__ == "SiLU"  # low IFM convs
    assert type(layers[11].m[0].act).__name__ == "ReLU"
    assert type(layers[14].act).__name__ == "ReLU"  # the row's {act: ReLU}
    assert type(model.head.stems[0].act).__name__ == "SiLU"


def test_losses_are_the_anchor_and_anchor_free_objectives():
    assert loss_class(build_model("yolov7-tiny.yaml", nc=1)) is AnchorLoss
    assert loss_class(build_model("gold-yolo-n.yaml", nc=1)) is DetectionLoss


@pytest.mark.parametrize("name", MODELS)
def test_every_parameter_gets_a_gradient(name):
    torch.manual_seed(0)
    assert parameters_without_gradient(build_model(name, nc=2)) == []


@pytest.mark.parametrize("name", MODELS)
def test_fuse_keeps_outputs(name):
    torch.manual_seed(0)
    model = build_model(name, nc=2).eval()
    randomise_bn(model)
    assert fuse_error(model) <= 1e-4


# the default run exports both files unfused (tests/export/test_export_zoo_onnx.py); this one
# exports the fused model with non-trivial BatchNorm statistics (~3-5 s each)
@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_onnx_export_of_the_fused_model_matches(name, tmp_path):
    torch.manual_seed(0)
    model = build_model(name, nc=1).eval()
    randomise_bn(model)
    x = torch.rand(1, 3, 96, 96)
    path = export_onnx(copy.deepcopy(model).fuse(), x, tmp_path / "model.onnx")
    assert {n.domain for n in onnx.load(str(path)).graph.node} <= STANDARD_DOMAINS
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = torch.from_numpy(sess.run(None, {sess.get_inputs()[0].name: x.numpy()})[0])
    with torch.no_grad():
        want = model(x)
    scale = torch.ones(want.shape[1], 1)
    scale[:4] = 96.0
    assert ((got - want).abs() / scale).max() <= 1e-4


@pytest.fixture(scope="module")
def fixed_batch(tmp_path_factory):
    """Four one-class scenes as one batch (no augmentation): what the fixed-batch test overfits."""
    data = write_scenes(tmp_path_factory.mktemp("scenes"), n=4, size=96, copies=1)
    files = sorted((data.parent / "images" / "train").glob("*.png"))
    ds = YOLODataset(files, imgsz=96, augment=False, verbose=False)
    return next(iter(build_dataloader(ds, len(files), workers=0, shuffle=False)))


@pytest.mark.slow  # ~17-35 s each on 2 shared cores at one thread
@pytest.mark.parametrize("name", MODELS)
def test_it_fits_a_fixed_batch(name, fixed_batch):
    """40 AdamW steps on four fixed scenes with the objective training picks halve the box loss."""
    torch.manual_seed(0)
    model = build_model(name, nc=1).train()
    criterion = build_criterion(model, {"imgsz": 96})
    opt = torch.optim.AdamW(model.parameters(), lr=0.003)
    imgs = fixed_batch["img"].float() / 255
    boxes = []
    for _ in range(STEPS):
        loss, items = criterion(model(imgs), fixed_batch)
        opt.zero_grad()
        loss.sum().backward()
        opt.step()
        boxes.append(float(items[0]))
    assert all(b == b for b in boxes)
    assert sum(boxes[-3:]) / 3 < 0.5 * boxes[0], boxes


def _train(name: str, tmp_path, epochs: int):
    return learning_run(name, tmp_path, epochs)


@pytest.mark.slow  # ~25-80 s each on 2 shared cores at one thread
@pytest.mark.parametrize("name", MODELS)
def test_it_learns_and_validates(name, tmp_path):
    """The whole path: train() with its data pipeline, checkpoint, reload, validator.

    15 epochs of one step: the box loss falls by a fifth at least (the fixed-batch test above checks
    the fit itself; the v5 objective's objectness target is the IoU, so it rises as boxes fit).
    """
    epochs = 15
    run, data = _train(name, tmp_path, epochs)
    with open(run / "results.csv", newline="") as f:
        boxes = [float(r["train/box_loss"]) for r in csv.DictReader(f)]
    assert len(boxes) == epochs
    assert boxes[-1] < 0.8 * boxes[0], boxes
    val = YOLODataset(sorted((data.parent / "images" / "val").glob("*.png")), imgsz=96, verbose=False)
    model = load_model(run / "weights" / "last.pt")
    assert count_params(model) == count_params(build_model(name, nc=1))
    metrics = validate(model, build_dataloader(val, 4, workers=0, shuffle=False), verbose=False)
    assert 0.0 <= metrics["map50_95"] <= metrics["map50"] <= 1.0, metrics
