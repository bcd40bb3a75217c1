"""Shared fixtures of the engine tests: tiny model configs and tiny synthetic data sets."""

from pathlib import Path

import pytest

from uadlib.data.synth import make_uad_dataset
from uadlib.models.zoo import resolve_config


def tiny_model_config(base: str = "yolov8.yaml") -> dict:
    """The base config at a very small width (8-64 channels): trains in a fraction of a second per step."""
    cfg, _ = resolve_config(base)
    cfg["scales"] = {"t": [0.33, 0.0625, 1024]}
    cfg["scale"] = "t"
    return cfg


@pytest.fixture
def tiny_model():
    """``tiny_model(base="yolov8.yaml") -> dict``: a zoo config at a very small width."""
    return tiny_model_config


@pytest.fixture(scope="session")
def uad_1cls(tmp_path_factory) -> Path:
    """Dataset YAML of 8 training and 4 validation 64-px synthetic scenes, one class (``obstacle``)."""
    root = tmp_path_factory.mktemp("engine_data")
    return make_uad_dataset(root / "uad", n_train=8, n_val=4, imgsz=64, seed=0, merge_classes=True)


@pytest.fixture(scope="session")
def uad_4cls(tmp_path_factory) -> Path:
    """The same scenes with their four classes (pole, tree, car, person), like the default data."""
    root = tmp_path_factory.mktemp("engine_data4")
    return make_uad_dataset(root / "uad4", n_train=8, n_val=4, imgsz=64, seed=0)
