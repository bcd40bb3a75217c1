"""Optimizer parameter groups, the learning-rate schedule and warm-up (the YOLO ecosystem's recipe).

Three parameter groups, in this order (the order is part of the checkpoint format):

0. weights of convolutions and linear layers (and any other non-bias parameter): weight decay;
1. weights of normalisation layers (BatchNorm, GroupNorm, LayerNorm ...): no weight decay;
2. biases: no weight decay; during warm-up their learning rate falls from ``warmup_bias_lr``.

Decaying the scale of a normalisation layer or a bias only pulls the network towards a
different function without regularising its capacity, so they are excluded.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

NORM_TYPES = (nn.modules.batchnorm._BatchNorm, nn.GroupNorm, nn.LayerNorm, nn.modules.instancenorm._InstanceNorm)
BIAS_GROUP = 2


def param_groups(model: nn.Module) -> tuple[list[nn.Parameter], list[nn.Parameter], list[nn.Parameter]]:
    """Trainable parameters split into (decayed weights, norm weights, biases)."""
    decay, norm, bias = [], [], []
    seen: set[int] = set()
    for module in model.modules():
        for name, p in module.named_parameters(recurse=False):
            if not p.requires_grad or id(p) in seen:
                continue
            seen.add(id(p))
            if name == "bias":
                bias.append(p)
            elif isinstance(module, NORM_TYPES):
                norm.append(p)
            else:
                decay.append(p)
    return decay, norm, bias


def build_optimizer(
    model: nn.Module, name: str = "SGD", lr: float = 0.01, momentum: float = 0.937, weight_decay: float = 5e-4
) -> torch.optim.Optimizer:
    """SGD (Nesterov), Adam or AdamW over the three groups of :func:`param_groups`.

    ``weight_decay`` applies to group 0 only. Adam's ``beta1`` is ``momentum``. AdamW gets its
    decay through the group setting too (decoupled, as AdamW defines it).
    """
    decay, norm, bias = param_groups(model)
    groups = [
        {"params": decay, "weight_decay": weight_decay},
        {"params": norm, "weight_decay": 0.0},
        {"params": bias, "weight_decay": 0.0},
    ]
    opt: torch.optim.Optimizer
    if name == "SGD":
        opt = torch.optim.SGD(groups, lr=lr, momentum=momentum, nesterov=True)
    elif name in ("Adam", "AdamW"):
        cls = torch.optim.AdamW if name == "AdamW" else torch.optim.Adam
        opt = cls(groups, lr=lr, betas=(momentum, 0.999))
    else:
        raise ValueError(f"optimizer must be SGD, Adam or AdamW, got {name!r}")
    for g in opt.param_groups:
        g["initial_lr"] = lr
    return opt


def lr_factor(epochs: int, lrf: float, cosine: bool = False) -> Callable[[float], float]:
    """The schedule's multiplier of lr0 at epoch ``x``: 1 at x = 0, ``lrf`` at x = ``epochs`` and after it
    (the ``extra_epochs`` train at the final rate).

    Linear: ``(1 - x / epochs) (1 - lrf) + lrf``; cosine: ``lrf + (1 - lrf) (1 + cos(pi x / epochs)) / 2``.
    """
    if cosine:
        return lambda x: lrf + (1.0 - lrf) * (1.0 + math.cos(math.pi * min(x, epochs) / epochs)) / 2.0
    return lambda x: (1.0 - min(x, epochs) / epochs) * (1.0 - lrf) + lrf


def warmup_iterations(warmup_epochs: float, batches_per_epoch: int) -> int:
    """Warm-up length in iterations: ``warmup_epochs`` epochs but at least 100 (0 when disabled)."""
    return max(round(warmup_epochs * batches_per_epoch), 100) if warmup_epochs > 0 else 0


def set_epoch_lr(optimizer: torch.optim.Optimizer, factor: float) -> None:
    """Scheduled learning rate of an epoch: ``initial_lr * factor`` for every group."""
    for g in optimizer.param_groups:
        g["lr"] = g["initial_lr"] * factor


def apply_warmup(
    optimizer: torch.optim.Optimizer,
    ni: int,
    nw: int,
    factor: float,
    warmup_bias_lr: float,
    warmup_momentum: float,
    momentum: float,
) -> None:
    """Iteration ``ni`` of ``nw`` warm-up iterations: ramp learning rates and momentum linearly.

    Weights start at learning rate 0, biases at ``warmup_bias_lr``; all end at the epoch's
    scheduled rate ``initial_lr * factor``. SGD's momentum ramps from ``warmup_momentum``.
    """
    xp = [0, nw]
    for j, g in enumerate(optimizer.param_groups):
        start = warmup_bias_lr if j == BIAS_GROUP else 0.0
        g["lr"] = float(np.interp(ni, xp, [start, g["initial_lr"] * factor]))
        if "momentum" in g:
            g["momentum"] = float(np.interp(ni, xp, [warmup_momentum, momentum]))


def accumulation_steps(ni: int, nw: int, nbs: int, batch: int) -> int:
    """Batches per optimizer step: ``nbs / batch``, ramped from 1 during warm-up."""
    target = max(nbs / batch, 1.0)
    if ni < nw:
        return max(1, round(float(np.interp(ni, [0, nw], [1.0, target]))))
    return max(1, round(target))
