"""YAML -> detector graphs, the model zoo and checkpoints."""

from __future__ import annotations

from pathlib import Path

import uadlib.nn  # noqa: F401  (registers the blocks)
from uadlib.models.builder import ConfigError
from uadlib.models.checkpoint import (
    StateDictMismatch,
    atomic_save,
    import_state_dict,
    load_model,
    read_checkpoint,
    save_checkpoint,
)
from uadlib.models.detection import DetectionModel
from uadlib.models.zoo import resolve_config


def build_model(
    cfg: str | Path | dict = "yolov8n.yaml", nc: int | None = None, activation=None, in_chs: int = 3
) -> DetectionModel:
    """Build a detector from a zoo name (``"yolov8n.yaml"``), a YAML path or a dict."""
    return DetectionModel(cfg, in_chs=in_chs, nc=nc, activation=activation)


__all__ = [
    "ConfigError",
    "DetectionModel",
    "StateDictMismatch",
    "atomic_save",
    "build_model",
    "import_state_dict",
    "load_model",
    "read_checkpoint",
    "save_checkpoint",
    "resolve_config",
]
