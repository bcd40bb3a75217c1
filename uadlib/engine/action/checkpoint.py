"""The checkpoint of an action-decision training run: its format tag, writer and reader, and resuming.

A checkpoint is a plain dict (``torch.load(..., weights_only=True)``): the network's weights and
layer sizes, the action names, step alpha and patch context the tracker needs, the configuration,
and the run's state (stage, counters, rewards, optimizer, random generators) so a run resumes exactly.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import torch

from uadlib.core.compat import ACTION_CHECKPOINT_FORMAT, ACTION_NET, checkpoint_kind, kind_problem
from uadlib.engine.action.config import ActionTrainConfig
from uadlib.engine.action.loop import TrainState, make_optimizer
from uadlib.models.action_net import ActionNet, ActionNetConfig
from uadlib.track.actions import ACTIONS

# the checkpoint's tag: written by checkpoint_dict, checked by read_action_checkpoint (both here); defined
# with the other format tags in uadlib.core.compat
CHECKPOINT_FORMAT = ACTION_CHECKPOINT_FORMAT


def _rng_state(rng: np.random.Generator) -> dict:
    return {"numpy": rng.bit_generator.state, "torch": torch.get_rng_state()}


def checkpoint_dict(
    net: ActionNet,
    cfg: ActionTrainConfig,
    state: TrainState,
    opt: torch.optim.Optimizer,
    rng: np.random.Generator,
    fitness: float,
) -> dict:
    """Plain data only: loads with ``torch.load(path, weights_only=True)``."""
    return {
        "format": CHECKPOINT_FORMAT,
        "model": {k: v.detach().clone() for k, v in net.state_dict().items()},
        "net": net.config.to_dict(),
        "actions": list(ACTIONS),
        "alpha": cfg.alpha,
        "context": cfg.context,
        "fitness": float(fitness),
        "cfg": cfg.to_dict(),
        "train_state": {
            "stage": state.stage,
            "epoch": state.epoch,
            "episodes": state.episodes,
            "row": state.row,
            "best_fitness": state.best_fitness,
            "rewards": list(state.rewards),
            "steps": list(state.steps),
            "opt_stage": state.opt_stage,
            "optimizer": opt.state_dict(),
            "rng": _rng_state(rng),
        },
    }


def read_action_checkpoint(path: str | os.PathLike) -> dict:
    """A checkpoint written by :func:`~uadlib.engine.action.run.train_actions`; ValueError in one line when not."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such checkpoint")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises several types for corrupt or foreign files
        raise ValueError(f"{path}: not a readable checkpoint ({type(e).__name__})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        wrong = kind_problem(str(path), checkpoint_kind(ckpt), ACTION_NET, "uad-track-train")
        raise ValueError(wrong or f"{path}: not an action-network checkpoint written by uad-track-train")
    return ckpt


def net_from_checkpoint(ckpt: dict) -> ActionNet:
    net = ActionNet(ActionNetConfig.from_dict(ckpt["net"]))
    net.load_state_dict(ckpt["model"])
    return net.eval()


def restore_state(
    ckpt: dict, net: ActionNet, cfg: ActionTrainConfig
) -> tuple[TrainState, torch.optim.Optimizer, np.random.Generator]:
    """Load ``ckpt`` into ``net``; the run state, optimizer and generator to continue with under ``cfg``."""
    ts = ckpt["train_state"]
    net.load_state_dict(ckpt["model"])
    state = TrainState(
        ts["stage"], ts["epoch"], ts["episodes"], ts["row"], ts["best_fitness"], list(ts["rewards"]), list(ts["steps"])
    )
    if state.stage == "done":  # a longer run was asked for
        state.stage = "sl" if state.epoch < cfg.epochs and not state.episodes else "rl"
    if state.stage == "sl" and state.epoch >= cfg.epochs:
        state.stage = "rl"
    state.opt_stage = "sl" if state.stage == "sl" else "rl"
    opt = make_optimizer(cfg, net, state.opt_stage)
    if ts["opt_stage"] == state.opt_stage:
        opt.load_state_dict(ts["optimizer"])
    elif state.opt_stage == "rl":
        state.best_fitness = -math.inf  # as if the run had gone on: best.pt now follows the reward
    rng = np.random.default_rng()
    rng.bit_generator.state = ts["rng"]["numpy"]
    torch.set_rng_state(ts["rng"]["torch"])
    return state, opt, rng
