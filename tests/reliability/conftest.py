"""Fixtures of the reliability tests: the engine tests' tiny models and data, and helpers to break data
and checkpoints."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import yaml

_spec = importlib.util.spec_from_file_location("_engine_conftest", Path(__file__).parents[1] / "engine" / "conftest.py")
assert _spec is not None and _spec.loader is not None
_engine = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_engine)

uad_1cls = _engine.uad_1cls
tiny_model_config = _engine.tiny_model_config


@pytest.fixture(scope="session")
def unusable_data(tmp_path_factory) -> Path:
    """A dataset YAML whose every image is unreadable (bytes that decode as no image)."""
    root = tmp_path_factory.mktemp("unusable")
    for split in ("train", "val"):
        (root / "images" / split).mkdir(parents=True)
        (root / "labels" / split).mkdir(parents=True)
        for i in range(3):
            (root / "images" / split / f"{i}.jpg").write_bytes(b"this is not an image")
            (root / "labels" / split / f"{i}.txt").write_text("0 0.5 0.5 0.2 0.2\n")
    (root / "data.yaml").write_text("path: .\ntrain: images/train\nval: images/val\nnames:\n  0: obstacle\n")
    return root / "data.yaml"


def truncate(path: Path, keep: float = 0.5) -> None:
    """Cut a file short, as a kill during a plain (non-atomic) write or a full disk would."""
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def exit_status(main, argv: list[str]) -> int:
    """A command's exit status run in-process: what ``main`` returns, or the status a parser error exits with."""
    try:
        return main(argv)
    except SystemExit as e:
        return int(e.code or 0)


@pytest.fixture(scope="module")
def tiny_yaml(tmp_path_factory) -> Path:
    """The tiny YOLOv8 config of the engine tests, as a model YAML file."""
    path = tmp_path_factory.mktemp("models") / "tiny-v8.yaml"
    path.write_text(yaml.safe_dump(tiny_model_config()))
    return path


def train_args(project: Path, model: Path, data: Path, *extra: str) -> list[str]:
    """uad-train's overrides for a one-epoch run of ``model`` on ``data`` at 64 px into ``project``."""
    return [
        f"model={model}",
        f"data={data}",
        "imgsz=64",
        "epochs=1",
        "batch=2",
        "nbs=2",
        "workers=0",
        f"project={project}",
        "progress=false",
        "plots=false",
        "warmup_epochs=0.05",
        "close_mosaic=0",
        *extra,
    ]
