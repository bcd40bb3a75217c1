"""One training epoch: warm-up, forward/backward, accumulation, the guarded optimizer step, EMA.

The loop is given what it works on (:class:`LoopParts`) and how (:class:`LoopSettings`); it knows
nothing of the trainer, so it can be driven on its own (tests, notebooks, other trainers).

Host-device synchronisation is kept to what a step needs: losses are accumulated as tensors on
the device and read (``.tolist()``) once per ``log_interval`` batches for the progress bar and
once at the end of the epoch; the per-step syncs are the non-finite guard's decisions whether to
apply the optimizer step (the AMP grad scaler makes the same sync anyway) and whether its result
is finite (else it is undone from a snapshot of the parameters and optimizer state).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

import torch
from torch import nn
from tqdm import tqdm

from uadlib.core.log import get_logger
from uadlib.engine.distributed import DistContext, any_rank
from uadlib.engine.ema import ModelEMA
from uadlib.engine.guard import NonFiniteGuard, StepSnapshot, all_finite_tensors
from uadlib.engine.optim import accumulation_steps, apply_warmup, set_epoch_lr, warmup_iterations

LOG = get_logger(__name__)


@dataclass(frozen=True)
class LoopSettings:
    """The config keys an epoch reads (see docs/training.md for their meaning)."""

    epochs: int
    batch: int
    nbs: int
    momentum: float
    warmup_epochs: float
    warmup_bias_lr: float
    warmup_momentum: float
    clip_grad: float
    close_mosaic: int = 0
    extra_epochs: int = 0
    log_interval: int = 10
    progress: bool = False
    verbose: bool = False

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> LoopSettings:
        """The settings of a resolved training config (extra keys are ignored)."""
        return cls(**{f.name: cfg[f.name] for f in fields(cls)})


class Batches(Protocol):
    """What a training loader must be: iterable over batches, with a length (batches per epoch)."""

    def __iter__(self) -> Iterator[dict]: ...

    def __len__(self) -> int: ...


@dataclass
class LoopParts:
    """What an epoch works on.

    Attributes:
        model: the model whose parameters are optimised (and averaged into ``ema``).
        train_model: what the batches go through: ``model`` itself or its DDP wrapper.
        criterion: ``criterion(outputs, targets) -> (loss_sum, loss_items)``.
        optimizer: its learning rates are set per epoch by ``lr_factor(epoch)`` (and by warm-up).
        loader: batches of ``YOLODataset.collate_fn`` (``img``, ``batch_idx``, ``cls``, ``bboxes``).
        loss_names: one name per loss item (``box_loss`` ...), for the progress bar.
        guard: counts skipped non-finite steps and aborts when they persist.
        ctx: this process's rank, world size and device.
        ema, scaler: the weight average and the AMP grad scaler, when used.
        sampler: ``set_epoch(epoch)`` is called on it before each epoch, when given.
        dataset: ``close_mosaic()`` is called on it for the last ``close_mosaic`` epochs, when given.
        batch_end: ``batch_end(epoch, batch, loss_items)`` after every batch, when given (the trainer's
            ``on_batch_end`` callbacks); ``loss_items`` stays on the device, so the loop adds no host sync.
    """

    model: nn.Module
    train_model: nn.Module
    criterion: Callable[[list[torch.Tensor], dict], tuple[torch.Tensor, torch.Tensor]]
    optimizer: torch.optim.Optimizer
    loader: Batches
    lr_factor: Callable[[float], float]
    loss_names: tuple[str, ...]
    guard: NonFiniteGuard
    ctx: DistContext = field(default_factory=DistContext)
    ema: ModelEMA | None = None
    scaler: torch.amp.GradScaler | None = None
    sampler: Any = None
    dataset: Any = None
    batch_end: Callable[[int, int, torch.Tensor], None] | None = None


class EpochLoop:
    """Runs training epochs over :class:`LoopParts` with :class:`LoopSettings`."""

    def __init__(self, parts: LoopParts, settings: LoopSettings):
        self.p, self.s = parts, settings
        self.params = [p for p in parts.model.parameters() if p.requires_grad]
        self.amp = parts.scaler is not None
        # the state at the start of this accumulation window and of the one before (see _step)
        self.snapshot, self.previous = StepSnapshot(), StepSnapshot()
        self.stepped = False  # the last window applied a step (undone too if the next window's loss is bad)

    def _close_mosaic(self, epoch: int) -> None:
        p, s = self.p, self.s
        n = s.close_mosaic
        if n and epoch >= s.epochs - n and p.dataset is not None and p.dataset.mosaic_enabled:
            p.dataset.close_mosaic()
            if p.ctx.main and s.verbose:
                LOG.info(f"epoch {epoch + 1}: mosaic and mixup off for the last {s.epochs - epoch} epochs")

    def run(self, epoch: int) -> list[float]:
        """Train one epoch; returns the mean of each loss item over the finite batches."""
        p, s = self.p, self.s
        p.train_model.train()
        if p.sampler is not None:
            p.sampler.set_epoch(epoch)
        self._close_mosaic(epoch)
        factor = p.lr_factor(epoch)
        set_epoch_lr(p.optimizer, factor)
        nb = len(p.loader)
        nw = warmup_iterations(s.warmup_epochs, nb)
        dev = p.ctx.device
        total = torch.zeros(len(p.loss_names), device=dev)
        n_good = torch.zeros((), device=dev)
        window_bad = torch.zeros((), dtype=torch.bool, device=dev)
        pending = 0
        batch_losses: list[torch.Tensor] = []
        bar = self._bar(epoch, nb)
        for i, batch in enumerate(bar if bar is not None else p.loader):
            ni = i + nb * epoch
            accumulate = accumulation_steps(ni, nw, s.nbs, s.batch)
            if ni < nw:
                apply_warmup(p.optimizer, ni, nw, factor, s.warmup_bias_lr, s.warmup_momentum, s.momentum)
            step_now = pending + 1 >= accumulate or i == nb - 1
            if pending == 0:
                self._take_snapshot()
            loss, items = self._forward_backward(batch, sync=step_now)
            finite = torch.isfinite(loss)
            window_bad |= ~finite
            total += torch.where(finite, items, torch.zeros_like(items))
            n_good += finite
            batch_losses.append(loss)
            pending += 1
            if step_now:  # accumulation windows end with the epoch: no gradients carry over a checkpoint
                self._step(window_bad, epoch, i)
                window_bad = torch.zeros_like(window_bad)
                pending = 0
            if p.batch_end is not None:
                p.batch_end(epoch, i, items)
            if bar is not None and ((i + 1) % s.log_interval == 0 or i == nb - 1):
                means = (total / n_good.clamp(min=1)).tolist()
                shown = {n.removesuffix("_loss"): f"{v:.3f}" for n, v in zip(p.loss_names, means)}
                bar.set_postfix(shown, refresh=False)
        if bar is not None:
            bar.close()
        if batch_losses:
            p.guard.observe(epoch, torch.stack(batch_losses).tolist())
        return (total / n_good.clamp(min=1)).tolist()

    def _bar(self, epoch: int, nb: int) -> tqdm | None:
        if not (self.p.ctx.main and self.s.progress):
            return None
        total = self.s.epochs + self.s.extra_epochs
        return tqdm(self.p.loader, total=nb, desc=f"epoch {epoch + 1}/{total}", dynamic_ncols=True, leave=False)

    def _forward_backward(self, batch: dict, sync: bool) -> tuple[torch.Tensor, torch.Tensor]:
        p = self.p
        dev = p.ctx.device
        imgs = batch["img"].to(dev, non_blocking=True).float() / 255
        targets = {k: batch[k].to(dev, non_blocking=True) for k in ("batch_idx", "cls", "bboxes")}
        no_sync = p.ctx.distributed and not sync
        with self._no_sync() if no_sync else nullcontext():
            with torch.autocast(device_type="cuda", dtype=torch.float16, enabled=self.amp):
                out = p.train_model(imgs)
            # the objective runs in float32: its assigner and DFL softmax are precision-sensitive
            out = [o.float() for o in out]
            loss_sum, items = p.criterion(out, targets)
            loss = loss_sum.sum() * p.ctx.world_size  # DDP averages gradients; scale back to the global sum
            scaler = self._scaler()
            (scaler.scale(loss) if scaler is not None else loss).backward()
        return loss.detach(), items.detach()

    def _no_sync(self) -> AbstractContextManager:
        """DDP's context that skips the gradient all-reduce (accumulation steps between optimizer steps)."""
        model = self.p.train_model
        if not isinstance(model, nn.parallel.DistributedDataParallel):
            raise TypeError(
                f"a distributed run needs the DistributedDataParallel wrapper as train_model, got "
                f"{type(model).__name__}"
            )
        return model.no_sync()

    def _scaler(self) -> torch.amp.GradScaler | None:
        """The AMP grad scaler when this loop uses AMP (decided by whether one was given), else None."""
        if not self.amp:
            return None
        if self.p.scaler is None:
            raise RuntimeError("EpochLoop: AMP was set up with a grad scaler, but parts.scaler is now None")
        return self.p.scaler

    def _tensors(self) -> list[torch.Tensor]:
        """The tensors a snapshot covers: the model's parameters and buffers, and its average's."""
        p = self.p
        out = list(p.model.state_dict().values())
        if p.ema is not None:
            out += list(p.ema.module.state_dict().values())
        return out

    def _take_snapshot(self) -> None:
        self.previous, self.snapshot = self.snapshot, self.previous
        ema = self.p.ema
        self.snapshot.take(self._tensors(), self.params, self.p.optimizer, ema_updates=ema.updates if ema else 0)

    def _undo(self, snap: StepSnapshot) -> None:
        extra = snap.restore(self._tensors(), self.params, self.p.optimizer)
        if self.p.ema is not None:
            self.p.ema.updates = int(extra["ema_updates"])  # type: ignore[call-overload]
        self.stepped = False

    def _step(self, window_bad: torch.Tensor, epoch: int, i: int) -> None:
        """The optimizer step, unless a loss of the window (or the gradient norm) was not finite.

        A window with a non-finite loss is not applied, and what it changed is undone (its forward
        passes update the BatchNorm statistics); the step just before it is undone as well (the
        weights it made gave the non-finite loss), so the run goes back to weights that gave finite
        losses. A step whose result is not finite is undone at once.
        """
        p = self.p
        scaler = self._scaler()
        if scaler is not None:
            scaler.unscale_(p.optimizer)
        max_norm = self.s.clip_grad if self.s.clip_grad > 0 else float("inf")
        norm = torch.nn.utils.clip_grad_norm_(self.params, max_norm)
        # with AMP the scaler handles overflow
        bad = window_bad if scaler is not None else window_bad | ~torch.isfinite(norm)
        if bool(any_rank(p.ctx, bad)):  # the step's first host sync
            p.optimizer.zero_grad(set_to_none=True)
            if scaler is not None:
                scaler.update()
            undo_previous = self.stepped and self.previous.valid
            self._undo(self.previous if undo_previous else self.snapshot)
            p.guard.bad(
                epoch, i, what="non-finite loss or gradient" + (" (the step before it undone)" if undo_previous else "")
            )
            return
        p.guard.good()
        if scaler is not None:
            scaler.step(p.optimizer)
            scaler.update()
        else:
            p.optimizer.step()
        p.optimizer.zero_grad(set_to_none=True)
        if bool(any_rank(p.ctx, ~all_finite_tensors(self.params))):  # finite inputs, non-finite result: undo it
            self._undo(self.snapshot)
            p.guard.bad(epoch, i, what="non-finite weights after the update")
            return
        self.stepped = True
        if p.ema is not None:
            p.ema.update(p.model)
