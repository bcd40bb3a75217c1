"""plot.png: mAP50 per arm with error bars (sample std over seeds) and the paper's figure where the
recipe gives one, and mAP50 against parameters; curves.png: every seed's validation curve, per arm."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from uadlib.core.files import atomic_write
from uadlib.core.plotting import matplotlib_api


def plot_table(rows: list[dict[str, Any]], out: Path, title: str = "") -> Path | None:
    """Two panels from :func:`uadlib.ablate.table.collect` rows; None without matplotlib or any evaluated arm.

    Uses matplotlib's object API with the Agg canvas (no pyplot state), like the trainer's plots.
    """
    done = [r for r in rows if "mAP50" in r]
    if not done:
        return None
    mpl = matplotlib_api()  # None without matplotlib (optional, extra [plots]); warns once
    if mpl is None:
        return None
    Figure, FigureCanvasAgg = mpl
    fig = Figure(figsize=(10, 4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 2, 1)
    names = [r["arm"] for r in done]
    means = [100 * r["mAP50"] for r in done]
    errs = [100 * (r.get("mAP50_std") or 0.0) for r in done]
    spread = any(errs)  # error bars only where some arm has several seeds
    yerr = errs if spread else None
    ax.bar(range(len(done)), means, yerr=yerr, capsize=4, color="tab:blue", alpha=0.8, label="measured")
    paper = [(i, float(r["paper"]["mAP50"])) for i, r in enumerate(done) if "mAP50" in r.get("paper", {})]
    if paper:  # the recipe's figures are in % already, like the papers' tables
        ax.plot(*zip(*paper), "kD", markersize=5, label="paper")
        ax.legend(fontsize=8)
    ax.set_xticks(range(len(done)), names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("mAP50 (%)")
    ax.set_title("mAP50 per arm" + (" (± std over seeds)" if spread else ""), fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax2 = fig.add_subplot(1, 2, 2)
    sized = [r for r in done if "params" in r]
    xs = [r["params"] / 1e6 for r in sized]
    ys = [100 * r["mAP50"] for r in sized]
    ax2.errorbar(xs, ys, yerr=[100 * (r.get("mAP50_std") or 0.0) for r in sized], fmt="o", capsize=3)
    for r, x, y in zip(sized, xs, ys):
        ax2.annotate(r["arm"], (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax2.set_xlabel("parameters (M)")
    ax2.set_ylabel("mAP50 (%)")
    ax2.set_title("mAP50 against parameters", fontsize=10)
    ax2.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    with atomic_write(out, "wb", fsync=False) as f:  # a --report beside running arms never sees half a PNG
        fig.savefig(f, format="png", dpi=110)
    return out


def plot_curves(
    curves: Mapping[str, Mapping[int, Sequence[tuple[int, float, float]]]], out: Path, title: str = ""
) -> Path | None:
    """One panel per arm with each seed's validation mAP50 by epoch (``curves[arm][seed]`` holds
    :func:`uadlib.ablate.arm.curve` rows) and its best so far dashed, on one shared scale; None without
    matplotlib or any curve."""
    arms = {name: seeds for name, seeds in curves.items() if any(len(c) for c in seeds.values())}
    if not arms:
        return None
    mpl = matplotlib_api()
    if mpl is None:
        return None
    Figure, FigureCanvasAgg = mpl
    cols = min(len(arms), 3)
    rows = math.ceil(len(arms) / cols)
    fig = Figure(figsize=(3.6 * cols, 2.8 * rows))
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False).ravel()
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
    for ax, (name, seeds) in zip(axes, arms.items()):
        for k, (seed, rows_) in enumerate(sorted(seeds.items())):
            if not rows_:
                continue
            epochs = [e for e, _, _ in rows_]
            values = [100 * m for _, m, _ in rows_]
            best = [max(values[: i + 1]) for i in range(len(values))]
            colour = colours[k % len(colours)]
            ax.plot(epochs, values, color=colour, lw=1, label=f"seed {seed}")
            ax.plot(epochs, best, color=colour, lw=1, ls="--", alpha=0.7)
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    for ax in axes[len(arms) :]:
        ax.set_visible(False)
    for ax in axes[(rows - 1) * cols :]:
        ax.set_xlabel("epoch")
    for ax in axes[::cols]:
        ax.set_ylabel("val mAP50 (%)")
    fig.suptitle((title + ": " if title else "") + "validation curves (dashed: best so far)", fontsize=11)
    fig.tight_layout()
    with atomic_write(out, "wb", fsync=False) as f:
        fig.savefig(f, format="png", dpi=100)
    return out
