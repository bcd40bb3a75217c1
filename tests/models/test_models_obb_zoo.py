"""Paper 004's comparison zoo (Tables 2 and 4) as models: counts beside the paper's, training on
oriented boxes, validation, export to ONNX and the runtime on the exported file."""

import csv
from pathlib import Path

import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.data import YOLODataset, build_dataloader
from uadlib.data.synth import make_landing_dataset
from uadlib.engine import train, validate
from uadlib.engine.criterion import loss_class
from uadlib.export import export_detector
from uadlib.losses import OBBLoss
from uadlib.models import load_model
from uadlib.models.zoo import resolve_config
from uadlib.nn import DEConv
from uadlib.profile import count_params
from uadlib.runtime import Detector

ATTENTION = {"yolov8n-obb-ca.yaml": 3.09e6, "yolov8n-obb-shuffle.yaml": 3.083e6, "yolov8n-obb-gam.yaml": 3.518e6}
HEADS = {"yolov8n-obb-lscd.yaml": 2.381e6, "yolov8n-obb-lsdecd.yaml": 2.597e6, "yolov8n-obb-ladh.yaml": 3.128e6}
ZOO = [*ATTENTION, *HEADS]


@pytest.mark.parametrize(("name", "paper"), ATTENTION.items())
def test_attention_variants_are_within_1_percent_of_paper_004(name, paper):
    assert count_params(build_model(name, nc=5)) == pytest.approx(paper, rel=0.01)


@pytest.mark.parametrize("name", ["yolov8n-obb-lscd.yaml", "yolov8n-obb-lsdecd.yaml"])
def test_shared_heads_are_within_3_percent_of_paper_004(name):
    assert count_params(build_model(name, nc=5)) == pytest.approx(HEADS[name], rel=0.03)


def test_dyhead_alone_is_within_1_percent_of_paper_004_and_is_cbam_dyhead_less_cbam():
    alone = count_params(build_model("yolov8n-obb-dyhead.yaml", nc=5))
    assert alone == pytest.approx(3.323e6, rel=0.01)  # Table 4, "Baseline + Dyhead"
    cbam = count_params(build_model("yolov8n-obb-cbam.yaml", nc=5)) - count_params(
        build_model("yolov8n-obb.yaml", nc=5)
    )
    assert alone == count_params(build_model("yolov8n-obb-cbam-dyhead.yaml", nc=5)) - cbam


def test_ladh_is_lighter_than_the_obb_head_unlike_the_paper_figure():
    # The documented LADH layout (depthwise-separable box branch, 1x1 class branch) is lighter than
    # the OBB head; paper 004's 3.128 M is heavier than its own baseline (docs/blocks-obb.md).
    ladh, base = (
        count_params(build_model("yolov8n-obb-ladh.yaml", nc=5)),
        count_params(build_model("yolov8n-obb.yaml", nc=5)),
    )
    assert ladh < base and ladh == pytest.approx(2.40e6, rel=0.01)


def test_heads_plug_into_the_obb_task_and_loss():
    for name in HEADS:
        model = build_model(name, nc=2)
        assert model.task == "obb" and loss_class(model) is OBBLoss


def _tiny(name: str) -> dict:
    """The config at width 1/16 (16-64 channels): trains in a fraction of a second per step."""
    cfg, _ = resolve_config(name)
    cfg["scales"] = {"t": [0.33, 0.0625, 1024]}
    cfg["scale"] = "t"
    return cfg


@pytest.fixture(scope="module")
def landing(tmp_path_factory) -> Path:
    """Four 64-px top-down landing scenes (vehicle, mark) in YOLO-OBB format, two for validation."""
    return make_landing_dataset(tmp_path_factory.mktemp("obbzoo") / "landing", n_train=4, n_val=2, imgsz=64, seed=0)


def _cfg(name: str, data: Path, tmp_path: Path, **kw) -> dict:
    cfg = {
        "model": _tiny(name),
        "data": str(data),
        "imgsz": 64,
        "epochs": 1,
        "batch": 2,
        "nbs": 2,
        "workers": 0,
        "project": str(tmp_path / "runs"),
        "progress": False,
        "verbose": False,
        "plots": False,
        "warmup_epochs": 0,
        "mosaic": 0.0,
        "close_mosaic": 0,
    }
    cfg.update(kw)
    return cfg


def _losses(run: Path) -> list[float]:
    with open(run / "results.csv", newline="") as f:
        return [sum(float(v) for k, v in r.items() if k.startswith("train/")) for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def trained(landing, tmp_path_factory):
    """``trained(name) -> run folder``: one epoch of the tiny config, trained once per module."""
    runs: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in runs:
            runs[name] = train(_cfg(name, landing, tmp_path_factory.mktemp(name.split(".")[0])))
        return runs[name]

    return get


# The default run trains LSDECD through the trainer (LSCD shares its code but for the tower, LADH
# is OBB with other branches); all three run with -m slow.
TRAINS = [pytest.param(n, marks=pytest.mark.slow) if n != "yolov8n-obb-lsdecd.yaml" else n for n in HEADS]


@pytest.mark.parametrize("name", TRAINS)
def test_new_heads_train_and_validate(name, trained, landing):
    run = trained(name)
    losses = _losses(run)
    assert len(losses) == 1 and np.isfinite(losses[0]) and losses[0] > 0
    model = load_model(run / "weights" / "last.pt").eval()
    assert model.task == "obb" and type(model.head).__name__ == type(build_model(name, nc=2).head).__name__
    files = sorted((landing.parent / "images" / "val").glob("*.jpg"))
    val = YOLODataset(files, imgsz=64, task="obb", nc=2, augment=False, verbose=False)
    metrics = validate(model, build_dataloader(val, 2, workers=0, shuffle=False), verbose=False)
    assert 0.0 <= metrics["map50"] <= 1.0


# Export takes ~3-8 s on the 2-core machine: the default run exports LSDECD (the re-parameterised
# DEConv is the part export changes); the other heads export with -m slow (and, full size, in
# tests/export/test_export_zoo_onnx.py).
EXPORTS = [pytest.param(n, marks=pytest.mark.slow) if n != "yolov8n-obb-lsdecd.yaml" else n for n in HEADS]


@pytest.mark.parametrize("name", EXPORTS)
def test_trained_heads_export_and_run_in_the_runtime(name, trained, tmp_path):
    """The checkpoint exports (fused, standard operators, verified) and uadlib.runtime reproduces PyTorch."""
    import onnx

    model = load_model(trained(name) / "weights" / "last.pt").eval()
    path = export_detector(model, tmp_path / "model.onnx", imgsz=64)
    assert {n.domain for n in onnx.load(str(path)).graph.node} <= {"", "ai.onnx"}
    # export fuses a copy: the user's LSDECD keeps its five-branch DEConvs
    assert all(m.fused is None for m in model.modules() if isinstance(m, DEConv))
    detector = Detector(path)
    assert detector.task == "obb"
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        want = model(x).numpy()
    got = detector.forward(x.numpy())
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, atol=2e-3, rtol=1e-3)


@pytest.fixture(scope="module")
def fixed_batch(landing):
    """The four training scenes as one batch (no augmentation): what the it-learns test overfits."""
    files = sorted((landing.parent / "images" / "train").glob("*.jpg"))
    ds = YOLODataset(files, imgsz=64, task="obb", nc=2, augment=False, verbose=False)
    return next(iter(build_dataloader(ds, len(files), workers=0, shuffle=False)))


# ~4-8 s per config on the 2-core machine: the six run with -m slow; the default run keeps LSDECD.
LEARNS = [pytest.param(n, marks=pytest.mark.slow) if n != "yolov8n-obb-lsdecd.yaml" else n for n in ZOO]


@pytest.mark.parametrize("name", LEARNS)
def test_it_learns(name, fixed_batch):
    """30 AdamW steps on four fixed scenes bring the OBB loss of every variant below half its start."""
    torch.manual_seed(0)
    model = build_model(_tiny(name), nc=2).train()
    criterion = OBBLoss(model)
    opt = torch.optim.AdamW(model.parameters(), lr=0.003)
    imgs = fixed_batch["img"].float() / 255
    totals = []
    for _ in range(30):
        loss, items = criterion(model(imgs), fixed_batch)
        opt.zero_grad()
        loss.sum().backward()
        opt.step()
        totals.append(float(items.sum()))
    assert all(np.isfinite(totals))
    assert np.mean(totals[-3:]) < 0.5 * totals[0], totals
