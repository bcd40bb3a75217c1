"""The two stages of action-decision training (paper 001, Sec. 2.1): supervised pre-training, then REINFORCE.

Stage 1 (``epochs`` x ``batches``): Gaussian-jittered copies of ground-truth boxes, each labelled with
the action of Eq. 2 (and ADNet's confidence label: target above IoU 0.7, background below 0.3);
cross-entropy on both heads with an empty action history; ``lr / (1 + lr_decay * epoch)``.

Stage 2 (``episodes``): per-frame tracking episodes sampled from the policy, starting at the previous
frame's box (jittered), ending on stop, an oscillation or ``max_actions``; the reward of Eq. 1 on the
final box is the return of every step (the intermediate rewards are zero and nothing is discounted),
and Eq. 3's update is the gradient of ``-sum_t log pi(a_t | s_t) * r`` (averaged over a batch of
episodes). Dropout is off while the policy acts; sampling from the softmax explores.

:class:`TrainState` is what a run has done so far; :mod:`uadlib.engine.action.checkpoint` saves it and
:mod:`uadlib.engine.action.run` drives the stages, the run folder and the export.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F

from uadlib.engine.action.config import ActionTrainConfig
from uadlib.engine.action.data import Jitter, run_episodes, supervised_batch
from uadlib.models.action_net import ActionNet, ActionNetConfig

SAVE_EVERY = 10  # REINFORCE updates between checkpoints
REWARD_WINDOW = 10  # updates averaged for best.pt's fitness in stage 2


@dataclass
class TrainState:
    stage: str = "sl"  # "sl", "rl" or "done"
    epoch: int = 0  # supervised epochs done
    episodes: int = 0  # REINFORCE episodes done
    row: int = 0  # results.csv rows written
    best_fitness: float = -math.inf
    rewards: list[float] = field(default_factory=list)  # per episode
    steps: list[int] = field(default_factory=list)  # decisions per episode
    opt_stage: str = "sl"  # the stage whose optimizer (and settings) the checkpoint's optimizer state is


def build_net(cfg: ActionTrainConfig) -> ActionNet:
    return ActionNet(ActionNetConfig.from_dict(cfg.net))


def make_optimizer(cfg: ActionTrainConfig, net: ActionNet, stage: str) -> torch.optim.Optimizer:
    lr = cfg.lr if stage == "sl" else cfg.rl_lr
    if cfg.optimizer == "adam":
        return torch.optim.Adam(net.parameters(), lr=lr, weight_decay=cfg.weight_decay)
    return torch.optim.SGD(net.parameters(), lr=lr, momentum=cfg.momentum, weight_decay=cfg.weight_decay)


def supervised_epoch(net, opt, pool, rng, cfg: ActionTrainConfig, epoch: int) -> dict:
    for group in opt.param_groups:
        group["lr"] = cfg.lr / (1 + cfg.lr_decay * epoch)
    jitter = Jitter(cfg.jitter_xy, cfg.jitter_scale, cfg.jitter_aspect)
    net.train()
    hist = torch.zeros(cfg.batch_frames * cfg.per_frame, net.config.history * net.config.n_actions)
    losses, correct, conf_ok, conf_n, n = [], 0, 0, 0, 0
    for _ in range(cfg.batches):
        patches, labels, conf = supervised_batch(
            pool,
            rng,
            jitter,
            cfg.batch_frames,
            cfg.per_frame,
            net.config.patch_size,
            cfg.context,
            cfg.alpha,
            cfg.colour_aug,
        )
        logits, conf_logits = net(patches, hist)
        loss = F.cross_entropy(logits, labels)
        if (conf >= 0).any():
            loss = loss + cfg.conf_weight * F.cross_entropy(conf_logits, conf, ignore_index=-1)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        correct += int((logits.argmax(1) == labels).sum())
        keep = conf >= 0
        conf_ok += int((conf_logits.argmax(1)[keep] == conf[keep]).sum())
        conf_n, n = conf_n + int(keep.sum()), n + len(labels)
    return {"loss": float(np.mean(losses)), "action_acc": correct / n, "conf_acc": conf_ok / max(conf_n, 1)}


def reinforce_update(net, opt, pool, rng, cfg: ActionTrainConfig) -> dict:
    jitter = Jitter(cfg.rl_jitter_xy, cfg.rl_jitter_scale, cfg.rl_jitter_aspect)
    net.eval()  # no dropout while acting: the policy's own sampling explores
    logp, r, steps = run_episodes(
        net,
        pool,
        rng,
        jitter,
        cfg.rl_frames,
        cfg.rl_per_frame,
        cfg.context,
        cfg.alpha,
        cfg.max_actions,
        cfg.reward_iou,
        cfg.colour_aug,
    )
    advantage = r - r.mean() if cfg.baseline else r
    loss = -(logp * advantage).mean()  # Eq. 3: grad log pi(s_t, a_t) r_t, summed over an episode's steps
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()
    return {"loss": float(loss.detach()), "rewards": r.tolist(), "steps": steps.tolist()}
