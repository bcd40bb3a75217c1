"""Checkpoints: plain dicts of tensors and plain data, written atomically.

A uadlib checkpoint holds ``model_yaml`` (the model description as a dict), ``model`` (the state
dict used for inference, the EMA weights when training kept one), ``names``, and whatever the
trainer adds (``epoch``, ``optimizer``, ``train_args`` ...). It loads with
``torch.load(path, weights_only=True)``: no pickled modules.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import torch
from torch import nn

from uadlib.core.compat import DETECTOR, checkpoint_kind, kind_problem
from uadlib.core.files import atomic_write
from uadlib.core.resources import shipped_path
from uadlib.models.detection import DetectionModel

WRAPPER_KEYS = ("model", "state_dict", "ema")  # where other training code nests its state dict
WRAPPER_PREFIXES = ("module.", "_orig_mod.")  # DDP and torch.compile wrappers


class StateDictMismatch(KeyError):
    """A state dict that does not fit the model: lists the missing, unexpected and mis-shaped keys."""

    def __init__(self, missing, unexpected, mismatched):
        self.missing, self.unexpected, self.mismatched = list(missing), list(unexpected), list(mismatched)
        parts = []
        for title, keys in (("missing", self.missing), ("unexpected", self.unexpected)):
            if keys:
                shown = ", ".join(keys[:12]) + (f" ... (+{len(keys) - 12} more)" if len(keys) > 12 else "")
                parts.append(f"{len(keys)} {title} keys: {shown}")
        if self.mismatched:
            shown = ", ".join(f"{k} {tuple(a)} vs model {tuple(b)}" for k, a, b in self.mismatched[:8])
            parts.append(f"{len(self.mismatched)} shape mismatches: {shown}")
        super().__init__("state dict does not match the model: " + "; ".join(parts))

    def __str__(self) -> str:
        return self.args[0]


def atomic_save(obj, path: str | os.PathLike) -> Path:
    """torch.save to a temporary file in the same folder, then rename over ``path``.

    The file gets the permissions a plain ``open`` would give it (see :func:`uadlib.core.files.atomic_write`).
    """
    with atomic_write(path) as f:
        torch.save(obj, f)
    return Path(path)


def unwrap_state_dict(state: Mapping) -> dict:
    """A state dict from a bare one, one nested under a common key, or one with DDP/compile prefixes.

    The first of :data:`WRAPPER_KEYS` whose value is a non-empty mapping of tensors is taken as the
    state dict; :data:`WRAPPER_PREFIXES` are stripped from every name.
    """
    for key in WRAPPER_KEYS:
        inner = state.get(key) if isinstance(state, Mapping) else None
        if isinstance(inner, Mapping) and inner and all(isinstance(v, torch.Tensor) for v in inner.values()):
            state = inner
            break
    out = {}
    for k, v in state.items():
        for p in WRAPPER_PREFIXES:
            k = k.removeprefix(p)
        out[k] = v
    return out


def read_state_dict(path: str | os.PathLike) -> dict:
    """The weights in ``path``: a uadlib checkpoint's ``model``, or a state dict of other YOLOv8 code
    (bare or nested, see :func:`unwrap_state_dict`), loaded with ``weights_only=True``."""
    path = Path(path)
    try:
        obj = read_checkpoint(path)["model"]
    except ValueError:  # not a uadlib checkpoint
        try:
            obj = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as e:  # torch's own message ends in its advice to load with weights_only=False
            raise ValueError(f"{path}: not a readable checkpoint or state dict ({_load_failure(e)})") from None
    if not isinstance(obj, Mapping):
        raise ValueError(f"{path}: holds a {type(obj).__name__}, not a state dict")
    return unwrap_state_dict(obj)


def import_state_dict(model: nn.Module, state: Mapping, strict: bool = True) -> nn.Module:
    """Load a state dict saved by other YOLOv8 code with the reference key layout.

    Raises :class:`StateDictMismatch` naming missing, unexpected and mis-shaped keys (with
    ``strict=False`` only the shape check applies and the matching tensors are loaded).
    """
    if not isinstance(state, Mapping):
        raise TypeError(f"expected a state dict (mapping of names to tensors), got {type(state).__name__}")
    state = unwrap_state_dict(state)
    own = model.state_dict()
    missing = [k for k in own if k not in state]
    unexpected = [k for k in state if k not in own]
    mismatched = [
        (k, v.shape, own[k].shape)
        for k, v in state.items()
        if k in own and isinstance(v, torch.Tensor) and v.shape != own[k].shape
    ]
    if mismatched or (strict and (missing or unexpected)):
        raise StateDictMismatch(missing, unexpected, mismatched)
    model.load_state_dict({k: v for k, v in state.items() if k in own}, strict=False)
    return model


def checkpoint_dict(model: DetectionModel, **extra) -> dict:
    """The plain-data checkpoint of ``model`` plus trainer extras."""
    return {
        "model_yaml": model.config(),
        "model": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "names": list(model.names),
        **extra,
    }


def save_checkpoint(path: str | os.PathLike, model: DetectionModel, **extra) -> Path:
    return atomic_save(checkpoint_dict(model, **extra), path)


def _load_failure(error: Exception) -> str:
    """Why torch.load failed, in one short line: never torch's advice to retry with ``weights_only=False``
    (that runs code from the file), only the first sentence of its longer messages."""
    text = " ".join(str(error).split())
    if "Weights only load failed" in text:
        text = "refused by torch.load(weights_only=True): not only tensors and plain data"
    else:
        text = text.split(". ")[0]
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def read_checkpoint(path: str | os.PathLike) -> dict:
    """Read a uadlib checkpoint (weights-only loading: no code in the file runs); a bare file name that is not
    in the working directory is looked up among the shipped weights (``uad-yolov8-flight.pt``)."""
    path = shipped_path("weights", path) or Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises several types for corrupt or foreign files
        raise ValueError(f"{path}: not a readable uadlib checkpoint ({_load_failure(e)})") from None
    if not isinstance(ckpt, dict) or "model_yaml" not in ckpt or "model" not in ckpt:
        wrong = kind_problem(str(path), checkpoint_kind(ckpt), DETECTOR, "this command")
        if wrong:  # an action network's checkpoint: say so rather than list its keys
            raise ValueError(wrong)
        keys = list(ckpt)[:8] if isinstance(ckpt, dict) else type(ckpt).__name__
        raise ValueError(f"{path}: not a uadlib checkpoint (needs 'model_yaml' and 'model'; found {keys})")
    return ckpt


def model_from_checkpoint(
    ckpt: Mapping, weights: str = "model", source: str | os.PathLike = "checkpoint"
) -> DetectionModel:
    """Rebuild the model of a checkpoint dict read by :func:`read_checkpoint` (``weights``: 'model' or 'ema')."""
    if weights not in ckpt or not isinstance(ckpt[weights], Mapping):
        raise KeyError(f"{source}: checkpoint has no {weights!r} weights")
    model = DetectionModel(ckpt["model_yaml"])
    import_state_dict(model, ckpt[weights])
    model.names = list(ckpt.get("names") or model.names)
    return model.eval()


def load_model(path: str | os.PathLike, weights: str = "model") -> DetectionModel:
    """Rebuild the model stored in a uadlib checkpoint (``weights`` picks 'model' or 'ema')."""
    return model_from_checkpoint(read_checkpoint(path), weights, source=path)


def release_checkpoint(src: str | os.PathLike, dst: str | os.PathLike, half: bool = True) -> Path:
    """Write the weights-only release of a training checkpoint: no optimizer, EMA or RNG state, float
    tensors in fp16 when ``half`` (a quarter of a ``last.pt``'s size); the model config, class names,
    metrics, training arguments and dataset record are kept, so the file trains, validates and exports
    like the original. Loading casts the tensors back to the model's dtype."""
    ckpt = read_checkpoint(src)
    ckpt.pop("train_state", None)
    if half:
        ckpt["model"] = {k: v.half() if v.is_floating_point() else v for k, v in ckpt["model"].items()}
    return atomic_save(ckpt, dst)
