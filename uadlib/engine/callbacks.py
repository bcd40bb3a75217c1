"""Training callbacks: functions the trainer calls at named points of a run.

Every callback is called as ``fn(trainer, *args)``, with the :class:`~uadlib.engine.trainer.Trainer`
first and the event's arguments after it (:data:`EVENTS`). Callbacks run on rank 0 only. A callback
asks the run to stop by setting ``trainer.stop = True``: the trainer looks at the flag at the end of
every epoch (after ``on_epoch_end``), so the epoch is finished, validated and checkpointed first.

A callback that raises ends the run: :class:`CallbackError` names it and its event in one line.
See docs/training.md ("Callbacks") for the table of events.
"""

from __future__ import annotations

import difflib
import warnings
from collections.abc import Callable, Iterable, Mapping
from typing import Any

Callback = Callable[..., Any]

# event -> its arguments after the trainer (the order they are passed in)
EVENTS: dict[str, tuple[str, ...]] = {
    "on_train_start": (),
    "on_epoch_start": ("epoch",),
    "on_batch_end": ("epoch", "batch", "loss_items"),
    "on_epoch_end": ("info",),
    "on_checkpoint": ("path", "epoch"),
    "on_fit_end": ("run_dir",),
    "on_exception": ("error",),
}


class CallbackError(RuntimeError):
    """A training callback raised; the message names the callback and its event."""


def check_event(event: str) -> str:
    """``event`` when it is a known event name, else a one-line ValueError with the closest names."""
    if event in EVENTS:
        return event
    close = difflib.get_close_matches(str(event), list(EVENTS), n=2, cutoff=0.5)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else f"; events: {', '.join(EVENTS)}"
    raise ValueError(f"unknown callback event {event!r}{hint}")


def callback_name(fn: Callback) -> str:
    """A readable name for a callback: its qualified name, or its class's for other callables."""
    name = getattr(fn, "__qualname__", None) or getattr(fn, "__name__", None)
    return str(name) if name else type(fn).__name__


class Callbacks:
    """The callbacks of one run, per event, in the order they were added."""

    def __init__(self, callbacks: Mapping[str, Callback | Iterable[Callback]] | None = None):
        self._by_event: dict[str, list[Callback]] = {e: [] for e in EVENTS}
        for event, fns in (callbacks or {}).items():
            for fn in [fns] if callable(fns) else list(fns):
                self.add(event, fn)

    def add(self, event: str, fn: Callback, first: bool = False) -> None:
        """Add ``fn`` to ``event``, last (or ``first``); an unknown event or a non-callable raises ValueError."""
        check_event(event)
        if not callable(fn):
            raise ValueError(f"callback for {event!r} must be callable, got {type(fn).__name__}")
        fns = self._by_event[event]
        fns.insert(0, fn) if first else fns.append(fn)

    def add_object(self, obj: object, first: bool = False) -> None:
        """Add every method of ``obj`` named like an event (a logger is such an object)."""
        for event in EVENTS:
            fn = getattr(obj, event, None)
            if fn is not None:
                self.add(event, fn, first)

    def has(self, event: str) -> bool:
        return bool(self._by_event[check_event(event)])

    def run(self, event: str, trainer: Any, *args: Any) -> None:
        """Call the callbacks of ``event``; the first that raises stops the others (CallbackError)."""
        for fn in self._by_event[check_event(event)]:
            try:
                fn(trainer, *args)
            except Exception as e:  # any error of user code: named with its event, one line
                text = " ".join(str(e).split()) or "no message"
                raise CallbackError(
                    f"callback {callback_name(fn)} on {event} failed: {type(e).__name__}: {text}"
                ) from e

    def run_on_exception(self, trainer: Any, error: BaseException) -> None:
        """The ``on_exception`` callbacks; one that raises too is a warning, so the first error is what propagates."""
        for fn in self._by_event["on_exception"]:
            try:
                fn(trainer, error)
            except Exception as e:
                text = " ".join(str(e).split()) or type(e).__name__
                message = f"callback {callback_name(fn)} on on_exception failed: {text}"
                warnings.warn(message, RuntimeWarning, stacklevel=2)


def epoch_info(
    row: Mapping[str, Any],
    *,
    epochs: int,
    loss_names: Iterable[str],
    seconds: float,
    fitness: float,
    best_epoch: int,
    improved: bool,
) -> dict[str, Any]:
    """What ``on_epoch_end`` receives, from the epoch's results.csv row (the same values, grouped)."""
    names = list(loss_names)
    return {
        "epoch": int(row["epoch"]),  # epochs done (1-based, as in results.csv)
        "epochs": int(epochs),
        "losses": {n: row[f"train/{n}"] for n in names},
        "lr": {k.removeprefix("lr/"): v for k, v in row.items() if k.startswith("lr/")},
        "metrics": {k.removeprefix("metrics/"): v for k, v in row.items() if k.startswith("metrics/")},
        "fitness": float(fitness),
        "best_epoch": int(best_epoch) + 1,
        "improved": bool(improved),
        "seconds": float(seconds),
        "train_seconds": float(row["time/train"]),
        "row": dict(row),
    }
