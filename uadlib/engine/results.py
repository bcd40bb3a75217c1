"""Run directories, the per-epoch CSV log (results.csv) and its plot (results.png)."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from uadlib.core.files import atomic_write
from uadlib.core.plotting import new_figure


class ResultsCSV:
    """``results.csv``: one row per epoch, columns fixed by the first row.

    Args:
        path: the CSV file.
        keep_until: on resume, rows of epochs after this one (written after the last checkpoint
            by the interrupted run) are dropped so the log matches the weights.
    """

    def __init__(self, path: str | os.PathLike, keep_until: int | None = None):
        self.path = Path(path)
        if keep_until is not None and self.path.is_file():
            with open(self.path, newline="") as f:
                rows = list(csv.DictReader(f))
            kept = [r for r in rows if int(float(r["epoch"])) <= keep_until]
            if kept:
                self._write(kept, list(rows[0].keys()))
            else:
                self.path.unlink()

    def _write(self, rows: Sequence[Mapping], fields: list[str], keep: str = "") -> None:
        """Write ``keep`` (the file's text so far) and ``rows`` through an atomic rewrite: a full disk or a
        kill leaves the previous file whole and names the file, where an append would leave half a row."""
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=fields)
        if not keep:
            writer.writeheader()
        writer.writerows(rows)
        with atomic_write(self.path, "w", fsync=False, encoding="utf-8") as f:
            f.write(keep + buffer.getvalue())

    def append(self, row: Mapping[str, float]) -> None:
        """Add one epoch's row; the columns are the file's (a key it lacks is dropped, a missing one empty)."""
        if self.path.is_file():
            with open(self.path, newline="", encoding="utf-8") as f:  # keep its line ends as written
                text = f.read()
            fields = next(csv.reader(io.StringIO(text)), None)
            if fields:
                self._write([{k: _fmt(row.get(k)) for k in fields}], fields, keep=text)
                return
        self._write([{k: _fmt(v) for k, v in row.items()}], list(row))

    def read(self) -> list[dict[str, float]]:
        if not self.path.is_file():
            return []
        with open(self.path, newline="") as f:
            return [{k: _parse(v) for k, v in r.items()} for r in csv.DictReader(f)]


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _parse(v: str) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def plot_results(csv_path: str | os.PathLike, out: str | os.PathLike | None = None) -> Path | None:
    """Plot every column of results.csv against the epoch into results.png (None without matplotlib).

    Uses matplotlib's object API with the Agg canvas, so it never touches pyplot's global state
    (safe in notebooks and worker threads); without matplotlib it writes nothing and warns once.
    """
    rows = ResultsCSV(csv_path).read()
    if not rows:
        return None
    keys = [k for k in rows[0] if k != "epoch"]
    cols = min(5, len(keys))
    lines = math.ceil(len(keys) / cols)
    fig = new_figure((3.2 * cols, 2.6 * lines))  # None without matplotlib (optional, extra [plots])
    if fig is None:
        return None
    epochs = [r["epoch"] for r in rows]
    for i, key in enumerate(keys):
        ax = fig.add_subplot(lines, cols, i + 1)
        ax.plot(epochs, [r[key] for r in rows], marker=".", linewidth=1.5)
        ax.set_title(key, fontsize=9)
        ax.set_xlabel("epoch", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(out) if out is not None else Path(csv_path).with_name("results.png")
    fig.savefig(out, dpi=120)
    return out
