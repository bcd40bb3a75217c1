"""Shared fixtures of the export tests: small models, a tiny calibration set, one export per case."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.models import resolve_config

# Rectangular (h, w) sizes small enough for a fast default run; multiples of every max stride used.
RECT = (64, 96)


def small_dyhead_config() -> dict:
    """yolov8n-obb-cbam-dyhead with a 16-channel, one-block DyHead tower (same blocks, less time)."""
    cfg, _ = resolve_config("yolov8n-obb-cbam-dyhead.yaml")
    head = cfg["head"][-1]
    head[3] = [head[3][0], 1, 16, 1]  # DyOBB [nc, ne, hidden, blocks]
    return cfg


def perturb_offsets(model: torch.nn.Module, std: float = 0.02, seed: int = 0) -> torch.nn.Module:
    """Give the (zero-initialised) offset predictors random weights, so samples leave the grid."""
    gen = torch.Generator().manual_seed(seed)
    for name, m in model.named_modules():
        if name.endswith(("conv_offset", "offset")) and isinstance(m, torch.nn.Conv2d):
            with torch.no_grad():
                m.weight.copy_(torch.randn(m.weight.shape, generator=gen) * std)
                m.bias.copy_(torch.randn(m.bias.shape, generator=gen))
    return model


CASES = {
    "detect": lambda: build_model("yolov8n.yaml", nc=3),
    "obb": lambda: build_model("yolov8n-obb.yaml", nc=2),
    "v5": lambda: build_model("yolov5n.yaml", nc=2),
    "v4": lambda: perturb_offsets(build_model("uad-yolov8-v4.yaml")),
    "dyhead": lambda: perturb_offsets(build_model(small_dyhead_config(), nc=2)),
}


@pytest.fixture(scope="session")
def models():
    """Case name -> a freshly built model (seeded), built once per session."""
    cache: dict[str, torch.nn.Module] = {}

    def get(name: str) -> torch.nn.Module:
        if name not in cache:
            torch.manual_seed(0)
            cache[name] = CASES[name]().eval()
        return cache[name]

    return get


@pytest.fixture(scope="session")
def exported(models, tmp_path_factory):
    """(case, precision) -> ExportReport of export_detector_report at RECT, exported once per session."""
    from uadlib.export import export_detector_report

    cache = {}
    root = tmp_path_factory.mktemp("exported")

    def get(name: str, precision: str = "fp32", **kwargs):
        key = (name, precision, tuple(sorted(kwargs.items())))
        if key not in cache:
            path = root / f"{name}-{precision}-{len(cache)}.onnx"
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cache[key] = export_detector_report(models(name), path, imgsz=RECT, half=precision == "fp16", **kwargs)
        return cache[key]

    return get


def write_image_set(root, n: int = 6, hw=(120, 160), seed: int = 0):
    """A dataset folder of ``n`` synthetic images (shapes on a gradient) and its YAML."""
    rng = np.random.default_rng(seed)
    (root / "images" / "train").mkdir(parents=True)
    for i in range(n):
        h, w = hw
        img = np.tile(np.linspace(40, 200, w, dtype=np.uint8), (h, 1))[..., None].repeat(3, 2).copy()
        for _ in range(4):
            x0, y0 = int(rng.integers(0, w - 20)), int(rng.integers(0, h - 20))
            color = tuple(int(c) for c in rng.integers(0, 255, 3))
            cv2.rectangle(img, (x0, y0), (x0 + int(rng.integers(8, 40)), y0 + int(rng.integers(8, 40))), color, -1)
        cv2.imwrite(str(root / "images" / "train" / f"{i:03d}.png"), img)
    yaml_file = root / "data.yaml"
    yaml_file.write_text(f"path: {root}\ntrain: images/train\nnames: [a, b, c]\n")
    return yaml_file


@pytest.fixture(scope="session")
def rect():
    return RECT


@pytest.fixture(scope="session")
def perturb():
    return perturb_offsets


@pytest.fixture(scope="session")
def calib_yaml(tmp_path_factory):
    return write_image_set(tmp_path_factory.mktemp("calib"))
