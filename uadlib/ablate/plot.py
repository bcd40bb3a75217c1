"""plot.png: mAP50 per arm with error bars (sample std over seeds) and the paper's figure where the
recipe gives one, and mAP50 against parameters."""

from __future__ import annotations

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
