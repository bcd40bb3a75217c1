"""The epoch loop on its own, without a Trainer: steps, accumulation, warm-up, the NaN guard, EMA, close_mosaic."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from uadlib.data import YOLODataset, build_dataloader, load_dataset_yaml
from uadlib.engine.criterion import build_criterion
from uadlib.engine.ema import ModelEMA
from uadlib.engine.guard import NonFiniteGuard
from uadlib.engine.loop import EpochLoop, LoopParts, LoopSettings
from uadlib.engine.optim import build_optimizer
from uadlib.models import build_model

SETTINGS = dict(
    epochs=2, batch=2, nbs=2, momentum=0.9, warmup_epochs=0.0, warmup_bias_lr=0.1, warmup_momentum=0.8, clip_grad=10.0
)


class BoxRegressor(nn.Module):
    """A one-layer "detector": (B, 3, H, W) -> [(B, 4)], trained to predict the mean box of its image."""

    def __init__(self):
        super().__init__()
        self.lin = nn.Linear(3, 4)

    def forward(self, x):
        return [self.lin(x.mean((2, 3)))]


class MeanBoxLoss:
    """Squared error to the image's mean box; ``nan_calls`` return a NaN loss (1-based call numbers)."""

    loss_names = ("box_loss",)

    def __init__(self, nan_calls=()):
        self.calls, self.nan_calls = 0, set(nan_calls)

    def __call__(self, out, targets):
        self.calls += 1
        pred, idx, boxes = out[0], targets["batch_idx"].long(), targets["bboxes"]
        target = torch.zeros_like(pred).index_add_(0, idx, boxes)
        target = target / torch.bincount(idx, minlength=len(pred)).clamp(min=1)[:, None]
        loss = (pred - target).pow(2).sum()
        if self.calls in self.nan_calls:
            loss = loss * float("nan")
        return loss[None], loss.detach()[None]


class CountingSGD(torch.optim.SGD):
    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.steps = 0
        for g in self.param_groups:
            g["initial_lr"] = g["lr"]  # the schedule's base (as build_optimizer sets it)

    def step(self, closure=None):
        self.steps += 1
        return super().step(closure)


def _batches(n: int, batch: int = 2, size: int = 8, seed: int = 0) -> list[dict]:
    g = torch.Generator().manual_seed(seed)
    out = []
    for _ in range(n):
        img = torch.randint(0, 255, (batch, 3, size, size), generator=g, dtype=torch.uint8)
        out.append(
            {
                "img": img,
                "batch_idx": torch.arange(batch).float(),
                "cls": torch.zeros(batch, 1),
                "bboxes": img.float().mean((2, 3))[:, :1].repeat(1, 4) / 255,
            }
        )
    return out


def _toy_parts(n_batches=4, nan_calls=(), ema=False, **kw) -> LoopParts:
    torch.manual_seed(0)
    model = BoxRegressor()
    opt = CountingSGD(model.parameters(), lr=0.1, momentum=0.9)
    return LoopParts(
        model=model,
        train_model=model,
        criterion=MeanBoxLoss(nan_calls),
        optimizer=opt,
        loader=_batches(n_batches),
        lr_factor=lambda epoch: 1.0,
        loss_names=("box_loss",),
        guard=NonFiniteGuard(abort_after=10),
        ema=ModelEMA(model, tau=1.0) if ema else None,
        **kw,
    )


def test_one_optimizer_step_per_batch_and_the_loss_falls():
    parts = _toy_parts(n_batches=4, ema=True)
    loop = EpochLoop(parts, LoopSettings(**SETTINGS))
    first = loop.run(0)
    for epoch in range(1, 6):
        last = loop.run(epoch)
    assert parts.optimizer.steps == 6 * 4 and parts.ema.updates == 6 * 4
    assert len(first) == 1 and last[0] < 0.5 * first[0]
    assert parts.guard.skipped == 0


@pytest.mark.parametrize("nbs, n_batches, steps", [(4, 4, 2), (6, 4, 2), (8, 5, 2)])
def test_gradients_accumulate_to_the_nominal_batch_and_the_epoch_ends_its_window(nbs, n_batches, steps):
    parts = _toy_parts(n_batches=n_batches)
    EpochLoop(parts, LoopSettings(**{**SETTINGS, "nbs": nbs})).run(0)
    # round(nbs / batch) batches per step; a partial window is stepped at the end of the epoch
    assert parts.optimizer.steps == steps
    assert all(p.grad is None for p in parts.model.parameters())  # nothing carries over


def test_non_finite_windows_are_skipped_and_counted():
    parts = _toy_parts(n_batches=4, nan_calls={2})
    start = {k: v.clone() for k, v in parts.model.state_dict().items()}
    with pytest.warns(RuntimeWarning, match="optimizer step skipped"):
        losses = EpochLoop(parts, LoopSettings(**{**SETTINGS, "nbs": 4})).run(0)
    # windows (1, 2) and (3, 4): the first holds the NaN batch and is dropped whole
    assert parts.guard.skipped == 1 and parts.optimizer.steps == 1
    assert all(torch.isfinite(v).all() for v in parts.model.state_dict().values())
    assert any(not torch.equal(v, start[k]) for k, v in parts.model.state_dict().items())
    assert losses[0] == losses[0]  # the mean over the finite batches


def test_warmup_sets_lr_and_momentum_per_iteration():
    parts = _toy_parts(n_batches=4)
    seen = []
    crit = parts.criterion

    def recording(out, targets):
        g = parts.optimizer.param_groups[0]
        seen.append((g["lr"], g["momentum"]))
        return crit(out, targets)

    parts.criterion = recording
    EpochLoop(parts, LoopSettings(**{**SETTINGS, "warmup_epochs": 1.0})).run(0)  # at least 100 iterations
    # 100 warm-up iterations: at iteration i the weights' lr is 0.1 i / 100, the momentum 0.8 + 0.1 i / 100
    lrs, moms = zip(*seen)
    assert lrs == pytest.approx([0.0, 0.001, 0.002, 0.003])
    assert moms == pytest.approx([0.8, 0.801, 0.802, 0.803])
    assert parts.optimizer.steps == 4  # accumulation ramps from one batch per step


class _Mosaic:
    mosaic_enabled = True

    def close_mosaic(self):
        self.mosaic_enabled = False


class _Sampler:
    def __init__(self):
        self.epochs = []

    def set_epoch(self, epoch):
        self.epochs.append(epoch)


def test_sampler_epochs_and_close_mosaic_for_the_last_epochs():
    parts = _toy_parts(n_batches=2, sampler=_Sampler(), dataset=_Mosaic())
    loop = EpochLoop(parts, LoopSettings(**{**SETTINGS, "epochs": 3, "close_mosaic": 1}))
    loop.run(0)
    loop.run(1)
    assert parts.dataset.mosaic_enabled
    loop.run(2)
    assert not parts.dataset.mosaic_enabled and parts.sampler.epochs == [0, 1, 2]


def test_a_tiny_detector_trains_on_synthetic_scenes_without_a_trainer(uad_1cls, tiny_model):
    torch.manual_seed(0)
    d = load_dataset_yaml(uad_1cls)
    model = build_model(tiny_model(), nc=1)
    ds = YOLODataset(d["train"], imgsz=64, augment=False, nc=1, verbose=False)
    loader = build_dataloader(ds, 4, workers=0, shuffle=False)
    cfg = {**SETTINGS, "epochs": 3, "batch": 4, "nbs": 4}
    criterion = build_criterion(model, {})  # the v8 loss with its default gains
    opt = build_optimizer(model, "SGD", 0.01, 0.9, 0.0)
    ema = ModelEMA(model)
    parts = LoopParts(
        model=model,
        train_model=model,
        criterion=criterion,
        optimizer=opt,
        loader=loader,
        lr_factor=lambda epoch: 1.0,
        loss_names=criterion.loss_names,
        guard=NonFiniteGuard(),
        ema=ema,
    )
    before = {k: v.clone() for k, v in model.state_dict().items()}
    loop = EpochLoop(parts, LoopSettings(**cfg))
    history = [loop.run(epoch) for epoch in range(3)]
    assert all(len(h) == 3 and all(v == v and v > 0 for v in h) for h in history)  # box, cls, dfl
    assert sum(history[-1]) < sum(history[0])
    assert ema.updates == 3 * 2 and parts.guard.skipped == 0  # 8 images, batch 4: two steps an epoch
    assert any(not torch.equal(v, before[k]) for k, v in model.state_dict().items())
