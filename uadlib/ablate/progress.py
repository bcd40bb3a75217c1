"""Progress across arms: which arm, which epoch, and about how long the whole recipe still needs.

The estimate is the epochs still to train times the mean epoch time seen so far (the arm's own when
it has one, else that of every arm), divided by the number of parallel jobs. Epoch counts and times
are read from each seed's ``results.csv``, so the same board serves one process and a pool of them.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from uadlib.core.log import get_logger

LOG = get_logger(__name__)


def duration(seconds: float) -> str:
    """``95`` -> ``1 min 35 s``; ``4000`` -> ``1 h 7 min``."""
    s = int(round(max(seconds, 0.0)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60} s"
    return f"{s // 3600} h {s % 3600 // 60} min"


def read_epochs(run: Path) -> tuple[int, float]:
    """(epochs logged, their summed seconds) of a run folder's results.csv; (0, 0.0) without one."""
    try:
        with open(run / "results.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    except FileNotFoundError:
        return 0, 0.0
    seconds = 0.0
    for r in rows:
        try:
            seconds += float(r.get("time") or 0.0)
        except ValueError:
            pass
    return len(rows), seconds


class Progress:
    """The state of every (arm, seed) unit of a recipe and one printed line per change.

    Args:
        units: ``(arm, seed, epochs)`` in the order they run.
        jobs: parallel processes (the time left is divided among them).
        printer: where lines go (default: INFO records of the ``uadlib`` logger).
    """

    def __init__(self, units: Sequence[tuple[str, int, int]], jobs: int = 1, printer: Callable[[str], None] = LOG.info):
        self.units = list(units)
        self.arms = list(dict.fromkeys(a for a, _, _ in self.units))
        self.jobs = max(1, jobs)
        self.printer = printer
        self.done = {(a, s): 0 for a, s, _ in self.units}
        self.seconds = {(a, s): 0.0 for a, s, _ in self.units}
        self.total = {(a, s): e for a, s, e in self.units}
        self.started = time.perf_counter()

    def left_s(self) -> float | None:
        """Estimated seconds to finish every unit; None before any epoch was timed."""
        timed = [(k, self.done[k], self.seconds[k]) for k in self.done if self.done[k] and self.seconds[k]]
        if not timed:
            return None
        overall = sum(s for _, _, s in timed) / sum(n for _, n, _ in timed)
        per_arm: dict[str, tuple[int, float]] = {}
        for (arm, _), n, s in timed:
            n0, s0 = per_arm.get(arm, (0, 0.0))
            per_arm[arm] = (n0 + n, s0 + s)
        left = 0.0
        for key, total in self.total.items():
            n, s = per_arm.get(key[0], (0, 0.0))
            left += (total - self.done[key]) * (s / n if n else overall)
        return left / self.jobs

    def update(self, arm: str, seed: int, done: int, total: int, seconds: float) -> None:
        """One epoch of ``arm``/``seed`` finished (``seconds`` 0: reused from an earlier run); prints a line."""
        key = (arm, seed)
        self.total[key] = total
        if seconds > 0:
            self.seconds[key] += seconds * max(done - self.done[key], 1)
        self.done[key] = done
        self.printer(self.line(arm, seed, seconds))

    def line(self, arm: str, seed: int, seconds: float) -> str:
        key = (arm, seed)
        position = f"[{self.arms.index(arm) + 1}/{len(self.arms)}] {arm} seed {seed}"
        what = f"epoch {self.done[key]}/{self.total[key]}" + (f" ({seconds:.1f} s)" if seconds else " (reused)")
        all_done, all_total = sum(self.done.values()), sum(self.total.values())
        left = self.left_s()
        eta = f", about {duration(left)} left" if left is not None and all_done < all_total else ""
        return f"uad-ablate: {position}: {what}; {all_done}/{all_total} epochs{eta}"

    def scan(self, arm_folder: Callable[[str], Path]) -> list[str]:
        """Read every unit's results.csv (a pool's children write them); print and return the lines of changes."""
        lines = []
        for arm, seed, _ in self.units:
            n, s = read_epochs(arm_folder(arm) / f"seed{seed}")
            key = (arm, seed)
            if n != self.done[key]:
                step = (s - self.seconds[key]) / max(n - self.done[key], 1) if n > self.done[key] else 0.0
                self.done[key], self.seconds[key] = n, s
                lines.append(self.line(arm, seed, step))
        for text in lines:
            self.printer(text)
        return lines
