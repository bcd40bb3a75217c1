"""Shared plumbing of the training objectives: hyperparameters, the head, and batch targets.

A batch carries its ground truth flat (``batch_idx`` (N,), ``cls`` (N, 1), ``bboxes`` (N, 4 or 5)
normalised); the assigners want it padded per image, ``(B, M, ...)`` with ``M`` the most boxes any
image has. :func:`pad_targets` does that without a Python loop over images or boxes; its only host
sync is reading ``M`` to size the padded tensor.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from typing import Any

import torch

from uadlib.core.boxes import xywh2xyxy


def resolve_hyp(defaults: Mapping[str, Any], overrides: Mapping[str, Any], owner: str) -> dict[str, Any]:
    """Defaults updated by keyword overrides; an unknown key raises with the closest known names."""
    unknown = [k for k in overrides if k not in defaults]
    if unknown:
        hints = []
        for key in unknown:
            close = difflib.get_close_matches(key, list(defaults), n=3)
            hints.append(f"{key!r}" + (f" (did you mean {', '.join(map(repr, close))}?)" if close else ""))
        raise TypeError(f"{owner}: unknown hyperparameter(s) {', '.join(hints)}; known: {sorted(defaults)}")
    return {**defaults, **overrides}


def resolve_head(model: Any, required: Sequence[str], owner: str) -> Any:
    """The detection head of ``model`` (``model.head``, through a DDP ``.module``), or ``model`` itself."""
    model = getattr(model, "module", model)
    head = getattr(model, "head", model)
    missing = [name for name in required if not hasattr(head, name)]
    if missing:
        raise TypeError(f"{owner}: the model's head lacks {missing} (needs {list(required)})")
    return head


def strides_of(head: Any, owner: str) -> tuple[float, ...]:
    """The head's strides as Python floats, read once so that the loss path never syncs for them."""
    strides = tuple(float(s) for s in torch.as_tensor(head.stride).flatten().tolist())
    if not strides or min(strides) <= 0:
        raise ValueError(f"{owner}: head.stride must be positive per level, got {strides} (model not built?)")
    return strides


def _check_batch(batch: Mapping[str, torch.Tensor], box_dim: int, batch_size: int, owner: str) -> None:
    for key in ("batch_idx", "cls", "bboxes"):
        if key not in batch:
            raise KeyError(f"{owner}: batch lacks {key!r} (needs batch_idx, cls, bboxes)")
    n = batch["batch_idx"].shape[0]
    if batch["cls"].numel() != n:
        raise ValueError(f"{owner}: batch['cls'] has {batch['cls'].numel()} values for {n} boxes")
    if tuple(batch["bboxes"].shape) != (n, box_dim):
        got = tuple(batch["bboxes"].shape)
        raise ValueError(f"{owner}: batch['bboxes'] must be ({n}, {box_dim}), got {got}")
    idx = batch["batch_idx"]
    # Range checks need the values on the host; they are free on CPU and skipped on accelerators.
    if n and idx.device.type == "cpu" and (idx.min() < 0 or idx.max() >= batch_size):
        raise ValueError(f"{owner}: batch_idx must lie in [0, {batch_size}), got [{idx.min()}, {idx.max()}]")


def pad_targets(
    batch: Mapping[str, torch.Tensor],
    batch_size: int,
    image_hw: tuple[float, float],
    box_dim: int,
    device: torch.device,
    owner: str,
    nc: int | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Flat normalised targets -> per-image padded pixel targets.

    Args:
        batch: ``batch_idx`` (N,), ``cls`` (N, 1), ``bboxes`` (N, box_dim) normalised xywh (+ angle).
        image_hw: input image (height, width) in pixels.
        box_dim: 4 (axis-aligned, returned as xyxy pixels) or 5 (oriented, returned as xywhr with
            xywh in pixels and the angle unchanged).
        nc: class count for a range check of ``cls`` (CPU only).
    Returns:
        labels (B, M, 1) float, boxes (B, M, 4 or 5), valid (B, M, 1) bool; ``M >= 1`` so that a
        batch without boxes runs through the same code with ``valid`` all false. Boxes keep their
        order inside each image.
    """
    _check_batch(batch, box_dim, batch_size, owner)
    idx = batch["batch_idx"].to(device).long()
    cls = batch["cls"].to(device).float().view(-1)
    boxes = batch["bboxes"].to(device).float()
    if nc is not None and cls.numel() and cls.device.type == "cpu" and (cls.min() < 0 or cls.max() >= nc):
        raise ValueError(f"{owner}: class ids must lie in [0, {nc}), got [{cls.min():g}, {cls.max():g}]")
    n = idx.shape[0]
    counts = torch.zeros(batch_size, dtype=torch.long, device=device).index_add_(0, idx, torch.ones_like(idx))
    m = max(int(counts.max()), 1) if n else 1  # the one host sync: the padded size
    # Slot of each box inside its image: its rank among that image's boxes (stable, keeps order).
    order = torch.sort(idx, stable=True).indices
    starts = counts.cumsum(0) - counts
    slot = torch.empty_like(idx)
    slot[order] = torch.arange(n, device=device) - starts[idx[order]]
    h, w = image_hw
    x, y, bw, bh = boxes[:, :4].unbind(1)
    pix = torch.stack((x * w, y * h, bw * w, bh * h), 1)  # scalars, not a new device tensor: no copy
    geo = xywh2xyxy(pix) if box_dim == 4 else torch.cat((pix, boxes[:, 4:5]), 1)
    labels = torch.zeros(batch_size, m, 1, device=device)
    out = torch.zeros(batch_size, m, box_dim, device=device)
    valid = torch.zeros(batch_size, m, 1, dtype=torch.bool, device=device)
    labels[idx, slot, 0] = cls
    out[idx, slot] = geo
    valid[idx, slot, 0] = True
    return labels, out, valid


def flatten_maps(maps: Sequence[torch.Tensor], channels: int, owner: str) -> torch.Tensor:
    """Per-level train maps (B, C, H, W) -> (B, A, C), levels concatenated, row-major per level."""
    if not isinstance(maps, (list, tuple)) or not maps:
        raise TypeError(f"{owner}: train output must be a non-empty list of per-level maps")
    for i, x in enumerate(maps):
        if x.dim() != 4 or x.shape[1] != channels:
            raise ValueError(f"{owner}: level {i} map must be (B, {channels}, H, W), got {tuple(x.shape)}")
    b = maps[0].shape[0]
    return torch.cat([x.reshape(b, channels, -1) for x in maps], 2).transpose(1, 2)
