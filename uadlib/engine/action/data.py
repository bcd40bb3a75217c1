"""What the action-decision network learns from: Gaussian-jittered boxes (supervised stage) and
per-frame tracking episodes (REINFORCE stage), drawn from sequences of frames with ground-truth boxes.

A sequence is anything with ``frames`` (T, H, W, 3) uint8 and ``boxes`` (T, 4) float xyxy, NaN
where the target is absent (``uadlib.worlds.pursuit.PursuitSequence`` is one).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from uadlib.models.action_net import ActionNet
from uadlib.track.actions import STOP, action_labels, apply_actions, history_vectors, oscillates, paired_iou, reward
from uadlib.track.adnet_patch import crop_patches


@dataclass(frozen=True)
class Jitter:
    """Gaussian box noise: centre shift in box sizes, log-scale and log-aspect changes."""

    xy: float = 0.3
    scale: float = 0.2
    aspect: float = 0.1

    def sample(self, rng: np.random.Generator, box: np.ndarray, n: int) -> np.ndarray:
        """(4,) xyxy -> (n, 4) jittered boxes."""
        w, h = box[2] - box[0], box[3] - box[1]
        cx = (box[0] + box[2]) / 2 + rng.normal(0, self.xy, n) * w
        cy = (box[1] + box[3]) / 2 + rng.normal(0, self.xy, n) * h
        s, a = np.exp(rng.normal(0, self.scale, n)), np.exp(rng.normal(0, self.aspect, n))
        nw, nh = np.maximum(w * s * a, 2.0), np.maximum(h * s / a, 2.0)
        return np.stack([cx - nw / 2, cy - nh / 2, cx + nw / 2, cy + nh / 2], axis=1).astype(np.float32)


class Recolour:
    """Colour augmentation of patches: channels in a random order, each scaled by 1 +- ``gain``.

    The pursuit targets are painted in random colours, so a network trained on a few sequences would
    otherwise learn their colours rather than their shapes. One draw per frame: all the patches of a
    frame (and all the steps of its episodes) see the same recolouring.
    """

    def __init__(self, rng: np.random.Generator, enabled: bool = True, gain: float = 0.2):
        self.enabled = enabled
        self.order = rng.permutation(3) if enabled else np.arange(3)
        self.gain = (1.0 + rng.uniform(-gain, gain, 3) if enabled else np.ones(3)).astype(np.float32)

    def __call__(self, patches: np.ndarray) -> np.ndarray:
        """(N, 3, P, P) float32 0..255 -> the same, recoloured."""
        if not self.enabled:
            return patches
        return np.clip(patches[:, self.order] * self.gain[None, :, None, None], 0, 255).astype(np.float32)


class FramePool:
    """Indices (sequence, frame) with a target box, and those whose previous frame has one too."""

    def __init__(self, sequences: Sequence, min_size: float = 4.0):
        if not sequences:
            raise ValueError("action training: no sequences to learn from")
        self.sequences = list(sequences)
        self.present, self.pairs = [], []
        for s, seq in enumerate(self.sequences):
            boxes = np.asarray(seq.boxes, dtype=np.float64)
            ok = np.all(np.isfinite(boxes), axis=1)
            ok &= np.minimum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]) >= min_size
            idx = np.flatnonzero(ok)
            self.present += [(s, int(t)) for t in idx]
            self.pairs += [(s, int(t)) for t in idx if t > 0 and ok[t - 1]]
        if not self.present:
            raise ValueError("action training: no frame of the sequences shows the target")
        if not self.pairs:
            self.pairs = [(s, t) for s, t in self.present]  # single frames: episodes start from the frame's own box

    def frame(self, s: int, t: int) -> tuple[np.ndarray, np.ndarray]:
        seq = self.sequences[s]
        return np.asarray(seq.frames[t]), np.asarray(seq.boxes[t], dtype=np.float32)

    def previous_box(self, s: int, t: int) -> np.ndarray:
        boxes = self.sequences[s].boxes
        prev = np.asarray(boxes[t - 1] if t > 0 else boxes[t], dtype=np.float32)
        return prev if np.all(np.isfinite(prev)) else np.asarray(boxes[t], dtype=np.float32)


def supervised_batch(
    pool: FramePool,
    rng,
    jitter: Jitter,
    frames: int,
    per_frame: int,
    patch: int,
    context: float,
    alpha: float,
    colour: bool = False,
):
    """Eq. 2 samples: (N, 3, P, P) patches, (N,) action labels, (N,) confidence labels (1 / 0 / -1 ignored)."""
    patches, labels, conf = [], [], []
    for k in rng.integers(0, len(pool.present), frames):
        image, gt = pool.frame(*pool.present[k])
        boxes = jitter.sample(rng, gt, per_frame)
        patches.append(Recolour(rng, colour)(crop_patches(image, boxes, patch, context)))
        labels.append(action_labels(boxes, gt, alpha))
        iou = paired_iou(boxes, gt[None])
        conf.append(np.where(iou > 0.7, 1, np.where(iou < 0.3, 0, -1)))  # ADNet's positive / negative bands
    return (
        torch.from_numpy(np.concatenate(patches)),
        torch.from_numpy(np.concatenate(labels)),
        torch.from_numpy(np.concatenate(conf)),
    )


def run_episodes(
    net: ActionNet,
    pool: FramePool,
    rng,
    jitter: Jitter,
    frames: int,
    per_frame: int,
    context: float,
    alpha: float,
    max_actions: int,
    reward_iou: float,
    colour: bool = False,
):
    """One batch of per-frame tracking episodes sampled from the policy.

    Each episode starts at a jittered copy of the previous frame's ground-truth box and ends on
    ``stop``, an oscillation or ``max_actions`` decisions; its reward is Eq. 1 on the final box
    (zero at every intermediate step). Returns the (E,) summed log-probabilities of the taken
    actions (with gradients), the (E,) rewards and the (E,) numbers of decisions.
    """
    cfg = net.config
    picks = [pool.pairs[k] for k in rng.integers(0, len(pool.pairs), frames)]
    images, gts, boxes, tints = [], [], [], []
    for s, t in picks:
        image, gt = pool.frame(s, t)
        images.append(image)
        tints.append(Recolour(rng, colour))
        gts.append(np.repeat(gt[None], per_frame, 0))
        boxes.append(jitter.sample(rng, pool.previous_box(s, t), per_frame))
    box = np.concatenate(boxes)  # (E, 4)
    gt = np.concatenate(gts)
    n = len(box)
    history = -np.ones((n, cfg.history), dtype=np.int64)  # newest first
    last3 = -np.ones((n, 3), dtype=np.int64)
    active = np.ones(n, dtype=bool)
    logp = torch.zeros(n)
    steps = np.zeros(n, dtype=np.int64)
    for _ in range(max_actions):
        idx = np.flatnonzero(active)  # ascending, so grouped by frame
        if not len(idx):
            break
        groups = [idx[idx // per_frame == f] for f in range(len(images))]
        patches = np.concatenate(
            [tints[f](crop_patches(images[f], box[g], cfg.patch_size, context)) for f, g in enumerate(groups) if len(g)]
        )
        logits, _ = net(torch.from_numpy(patches), torch.from_numpy(history_vectors(history[idx], cfg.n_actions)))
        dist = torch.distributions.Categorical(logits=logits)
        g = torch.Generator().manual_seed(int(rng.integers(1 << 31)))
        act = torch.multinomial(dist.probs.detach(), 1, generator=g)[:, 0]
        logp = logp.index_add(0, torch.from_numpy(idx), dist.log_prob(act))
        a = act.numpy().astype(np.int64)
        steps[idx] += 1
        moving = a != STOP
        box[idx[moving]] = apply_actions(box[idx[moving]], a[moving], alpha)
        if cfg.history:
            history[idx] = np.concatenate([a[:, None], history[idx, :-1]], axis=1)
        last3[idx] = np.concatenate([a[:, None], last3[idx, :2]], axis=1)
        active[idx[~moving | oscillates(last3[idx])]] = False
    return logp, torch.from_numpy(reward(box, gt, reward_iou)), steps
