"""The non-finite guard: skip or undo bad optimizer steps, warn, count, abort when they persist;
and the divergence warning (a finite loss that grew by orders of magnitude)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import torch

DIVERGENCE_FACTOR = 1e3  # a loss this many times its early median is diverging
REFERENCE_BATCHES = 10  # the early median is over the run's first finite batch losses


class NonFiniteLossError(RuntimeError):
    """Training stopped because too many consecutive steps had a non-finite loss, gradient or result."""


class NonFiniteGuard:
    """Bookkeeping of skipped optimizer steps, and the divergence check.

    The loop decides per optimizer step whether the loss (of any accumulated batch, on any rank)
    or, without AMP, the gradient norm was non-finite; such a step is skipped (gradients dropped,
    no optimizer or EMA update). A step whose inputs were finite but whose result is not (a huge
    learning rate) is undone from a :class:`StepSnapshot`. So the weights never take a NaN. This
    class counts the skips, warns on the first few and then every ``warn_every``-th, and raises
    :class:`NonFiniteLossError` after ``abort_after`` consecutive ones.

    :meth:`observe` takes an epoch's finite per-batch losses and warns (once per run) when the
    recent ones exceed :data:`DIVERGENCE_FACTOR` times the median of the first few of the first epoch.
    """

    def __init__(self, abort_after: int = 100, warn_first: int = 3, warn_every: int = 100, enabled_warnings=True):
        self.abort_after, self.warn_first, self.warn_every = int(abort_after), int(warn_first), int(warn_every)
        self.warnings = enabled_warnings
        self.skipped = 0
        self.consecutive = 0
        self.early: list[float] = []  # the first epoch's first finite batch losses (the divergence reference)
        self.diverged_warned = False

    def good(self) -> None:
        self.consecutive = 0

    def bad(self, epoch: int, batch: int, what: str = "a non-finite loss or gradient") -> None:
        self.skipped += 1
        self.consecutive += 1
        where = f"epoch {epoch + 1}, batch {batch + 1}"
        if self.consecutive >= self.abort_after:
            raise NonFiniteLossError(
                f"{self.consecutive} consecutive optimizer steps had a non-finite loss, gradient or result (last at "
                f"{where}; {self.skipped} skipped in all); none of them was applied. Training stopped. "
                "Try a lower lr0, a longer warm-up, amp=false, or check the labels."
            )
        if self.warnings and (self.skipped <= self.warn_first or self.skipped % self.warn_every == 0):
            warnings.warn(
                f"{what} at {where}: optimizer step skipped ({self.skipped} skipped so far)",
                RuntimeWarning,
                stacklevel=3,
            )

    @property
    def reference(self) -> float | None:
        """The median of the run's first finite batch losses (None before any)."""
        if not self.early:
            return None
        s = sorted(self.early)
        return s[len(s) // 2]

    def observe(self, epoch: int, losses: Sequence[float]) -> bool:
        """Record an epoch's finite batch losses (in order); warn once when they diverge. Returns True if so."""
        finite = [v for v in losses if math.isfinite(v)]
        if not self.early:  # the reference: the first finite batches of the first epoch that had any
            self.early = finite[:REFERENCE_BATCHES]
        ref = self.reference
        if ref is None or ref <= 0 or not finite or self.diverged_warned:
            return False
        recent = sorted(finite[-REFERENCE_BATCHES:])[len(finite[-REFERENCE_BATCHES:]) // 2]
        if recent <= DIVERGENCE_FACTOR * ref:
            return False
        self.diverged_warned = True
        if self.warnings:
            warnings.warn(
                f"epoch {epoch + 1}: the training loss is diverging: {recent:.4g} against {ref:.4g} early "
                f"in the run ({recent / ref:.3g}x, more than {DIVERGENCE_FACTOR:g}x); the weights are still "
                "finite but are unlikely to recover. Try a lower lr0 or a longer warm-up.",
                RuntimeWarning,
                stacklevel=2,
            )
        return True

    def state_dict(self) -> dict:
        return {
            "skipped": self.skipped,
            "consecutive": self.consecutive,
            "early": list(self.early),
            "diverged_warned": self.diverged_warned,
        }

    def load_state_dict(self, state: dict) -> None:
        self.skipped, self.consecutive = int(state.get("skipped", 0)), int(state.get("consecutive", 0))
        self.early = [float(v) for v in state.get("early", [])]
        self.diverged_warned = bool(state.get("diverged_warned", False))


class StepSnapshot:
    """The training state at one moment, to undo what came after: a step whose result is not finite,
    or the forward passes (BatchNorm statistics) and the step before a window whose loss is not.

    ``tensors`` are the model's (and its average's) state-dict tensors, parameters and buffers,
    copied into buffers allocated once and refilled in place; the optimizer state of ``params``
    (momentum buffers, Adam moments and step counts) likewise; ``extra`` holds plain values (the
    EMA update count). Costs one copy of each.
    """

    def __init__(self) -> None:
        self.tensors: list[torch.Tensor] = []
        self.state: dict[int, dict[str, object]] = {}
        self.extra: dict[str, object] = {}
        self.valid = False

    @torch.no_grad()
    def take(
        self,
        tensors: Sequence[torch.Tensor],
        params: Sequence[torch.Tensor],
        optimizer: torch.optim.Optimizer,
        **extra: object,
    ) -> None:
        if len(self.tensors) != len(tensors) or any(
            b.shape != t.shape or b.dtype != t.dtype for b, t in zip(self.tensors, tensors)
        ):
            self.tensors = [t.detach().clone() for t in tensors]
        else:
            for b, t in zip(self.tensors, tensors):
                b.copy_(t)
        state: dict[int, dict[str, object]] = {}
        for i, p in enumerate(params):
            st = optimizer.state.get(p)
            if not st:
                continue
            old = self.state.get(i, {})
            new: dict[str, object] = {}
            for k, v in st.items():
                buf = old.get(k)
                if isinstance(v, torch.Tensor):
                    if isinstance(buf, torch.Tensor) and buf.shape == v.shape and buf.dtype == v.dtype:
                        buf.copy_(v)
                    else:
                        buf = v.detach().clone()
                    new[k] = buf
                else:
                    new[k] = v
            state[i] = new
        self.state, self.extra, self.valid = state, dict(extra), True

    @torch.no_grad()
    def restore(
        self, tensors: Sequence[torch.Tensor], params: Sequence[torch.Tensor], optimizer: torch.optim.Optimizer
    ) -> dict[str, object]:
        """Copy the snapshot back (in place); returns its ``extra`` values."""
        if not self.valid:
            raise RuntimeError("StepSnapshot.restore: no snapshot taken")
        for t, b in zip(tensors, self.tensors):
            t.copy_(b)
        for i, p in enumerate(params):
            saved = self.state.get(i)
            if saved is None:
                optimizer.state.pop(p, None)  # the undone step created this state: drop it again
                continue
            st = optimizer.state[p]
            for k, v in saved.items():
                cur = st.get(k)
                if isinstance(v, torch.Tensor) and isinstance(cur, torch.Tensor) and cur.shape == v.shape:
                    cur.copy_(v)
                else:
                    st[k] = v.clone() if isinstance(v, torch.Tensor) else v
        return dict(self.extra)


def all_finite_tensors(tensors: Sequence[torch.Tensor]) -> torch.Tensor:
    """One boolean tensor: every element of every tensor is finite (no host sync)."""
    if not tensors:
        return torch.ones((), dtype=torch.bool)
    return torch.stack([torch.isfinite(t).all() for t in tensors]).all()
