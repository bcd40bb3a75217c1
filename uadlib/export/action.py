"""ONNX export of the action-decision network, checked in onnxruntime before it is reported written.

The file takes two inputs, ``patch`` (B, 3, P, P) float32 pixels 0..255 and ``history``
(B, k * A) float32, and gives ``actions`` (B, A) probabilities and ``confidence`` (B,) the target
probability; the batch is dynamic (the tracker scores many re-detection candidates in one call).
Its metadata (JSON strings, read at run time through onnxruntime) says what the tracker needs:
patch size, context, action names, step alpha, history length.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import torch

from uadlib.core.files import atomic_write
from uadlib.models.action_net import ActionNet, ActionNetProbabilities
from uadlib.track.actions import ACTIONS
from uadlib.track.adnet import ACTION_NET_FORMAT  # the reader's tag: one definition, beside the reader


def action_net_metadata(net: ActionNet, alpha: float, context: float, **extra) -> dict:
    """The metadata the tracker reads (:class:`uadlib.track.adnet.ActionNetSession`), plus ``extra``."""
    cfg = net.config
    return {
        "format": ACTION_NET_FORMAT,
        "task": "action-decision",
        "patch_size": int(cfg.patch_size),
        "context": float(context),
        "actions": list(ACTIONS[: cfg.n_actions]),
        "alpha": float(alpha),
        "history": int(cfg.history),
        "net": cfg.to_dict(),
        **extra,
    }


def _example(net: ActionNet, batch: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    cfg = net.config
    patch = torch.rand(batch, 3, cfg.patch_size, cfg.patch_size, generator=g) * 255
    hist = torch.zeros(batch, cfg.history * cfg.n_actions)
    idx = torch.randint(0, cfg.n_actions, (batch, cfg.history), generator=g)
    if cfg.history:
        hist.view(batch, cfg.history, cfg.n_actions).scatter_(2, idx[..., None], 1.0)
    return patch, hist


def export_action_net(
    net: ActionNet,
    path: str | os.PathLike,
    alpha: float,
    context: float = 1.0,
    opset: int = 17,
    atol: float = 1e-4,
    **extra,
) -> tuple[Path, float]:
    """Write ``net`` to ``path`` (atomically) with its metadata; return the path and the worst ONNX-vs-torch error.

    Raises ValueError when onnxruntime's outputs differ from PyTorch's by more than ``atol``.
    """
    import onnx
    import onnxruntime

    path = Path(path)
    model = ActionNetProbabilities(net).eval()
    patch, hist = _example(net, 3)
    tmp = path.with_name(f".{path.name}.export")
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the exporter's deprecation and tracer notices
            torch.onnx.export(
                model,
                (patch, hist),
                str(tmp),
                dynamo=False,
                opset_version=opset,
                input_names=["patch", "history"],
                output_names=["actions", "confidence"],
                dynamic_axes={n: {0: "batch"} for n in ("patch", "history", "actions", "confidence")},
            )
        proto = onnx.load(str(tmp))
        for key, value in action_net_metadata(net, alpha, context, **extra).items():
            entry = proto.metadata_props.add()
            entry.key, entry.value = key, json.dumps(value)
        data = proto.SerializeToString()
    finally:
        tmp.unlink(missing_ok=True)
    sess = onnxruntime.InferenceSession(data, providers=["CPUExecutionProvider"])
    patch, hist = _example(net, 5, seed=1)
    got = sess.run(None, {"patch": patch.numpy(), "history": hist.numpy()})
    with torch.no_grad():
        want = [t.numpy() for t in model(patch, hist)]
    worst = max(float(np.abs(g - w).max()) for g, w in zip(got, want))
    if worst > atol:
        raise ValueError(f"{path}: ONNX output differs from PyTorch by {worst:.3g} (> {atol})")
    with atomic_write(path) as f:
        f.write(data)
    return path, worst
