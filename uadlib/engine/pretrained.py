"""Loading pretrained tensors into a model before training (the ``weights`` key)."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from uadlib.core.log import get_logger
from uadlib.core.resources import shipped_names, shipped_path
from uadlib.engine import checkpoints as ck
from uadlib.engine.config import TrainConfigError
from uadlib.models.checkpoint import read_state_dict

LOG = get_logger(__name__)


def load_pretrained(model: nn.Module, path: str | Path, verbose: bool = True) -> int:
    """Load the tensors of a checkpoint or state dict whose names and shapes match ``model``; returns the count.

    ``path`` is a uadlib checkpoint or a state dict of other YOLOv8 code, bare, nested or with
    wrapper prefixes (:func:`uadlib.models.checkpoint.read_state_dict`), or the bare name of a checkpoint
    shipped in ``weights/`` (``uadlib.weights``).
    """
    path = shipped_path("weights", path) or path  # a bare name may be a checkpoint shipped with the library
    try:
        state = read_state_dict(path)
    except FileNotFoundError:
        known = ", ".join(shipped_names("weights")) or "none"
        raise TrainConfigError(f"key 'weights': checkpoint not found: {path} (shipped weights: {known})") from None
    except Exception as e:  # torch raises several types for corrupt or foreign files
        why = ck.load_error_text(e)
        raise TrainConfigError(f"key 'weights': {why if str(path) in why else f'{path}: {why}'}") from None
    own = model.state_dict()
    matched = {k: v for k, v in state.items() if k in own and isinstance(v, torch.Tensor) and v.shape == own[k].shape}
    if not matched:
        raise ValueError(f"{path}: no tensor matches the model by name and shape; not a compatible checkpoint")
    model.load_state_dict(matched, strict=False)
    if verbose:
        LOG.info(f"weights: {len(matched)}/{len(own)} tensors loaded from {path}")
    return len(matched)
