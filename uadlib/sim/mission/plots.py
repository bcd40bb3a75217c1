"""Figure of the simulated mapping mission: side view and altitude over time of several runs
(matplotlib, imported only when the figure is drawn)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uadlib.core.plotting import new_figure
from uadlib.sim.mission.loop import MissionConfig, MissionLog


def plot_missions(logs: dict[str, MissionLog], cfg: MissionConfig, path: str) -> Path | None:
    """Side view (north vs altitude) and altitude over time of several runs, saved as a PNG; the file, or
    None (one warning, no file) without matplotlib."""
    fig = new_figure((12, 4.4))
    if fig is None:
        return None
    from matplotlib.patches import Rectangle

    b = cfg.building
    ax, ax_t = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    ax.add_patch(Rectangle((b.lo[1], b.lo[2]), b.hi[1] - b.lo[1], b.hi[2] - b.lo[2], color="0.8", label="building"))
    first = next(iter(logs.values()))
    if "radar" in first.detectors:
        occ = first.detectors["radar"].vmap.occupied_centers()
        sel = np.abs(occ[:, 0]) < 2.0
        ax.plot(
            occ[sel, 1],
            occ[sel, 2],
            "s",
            ms=3,
            color="tab:purple",
            alpha=0.35,
            label="radar global map, |x| < 2 m (first run)",
        )
    for (label, log), style in zip(logs.items(), ["-", "--", "-.", ":"]):
        p = log.position
        (line,) = ax.plot(p[:, 1], p[:, 2], style, lw=1.6, label=label)
        ax_t.plot(log.time, p[:, 2], style, lw=1.6, color=line.get_color(), label=label)
        if log.avoiding.any():
            ax.plot(p[log.avoiding, 1], p[log.avoiding, 2], ".", ms=3, color=line.get_color())
            ax_t.plot(log.time[log.avoiding], p[log.avoiding, 2], ".", ms=3, color=line.get_color())
        if log.collided:
            ax.plot(p[-1, 1], p[-1, 2], "x", ms=9, mew=2, color="red")
            ax_t.plot(log.time[-1], p[-1, 2], "x", ms=9, mew=2, color="red")
    ax.set_xlim(min(cfg.start_xy[1], cfg.goal_xy[1]) - 5, max(cfg.start_xy[1], cfg.goal_xy[1]) + 5)
    ax.set_ylim(-0.5, max(log.position[:, 2].max() for log in logs.values()) + 2.5)
    ax.set_xlabel("north (m), along the path")
    ax.set_ylabel("altitude (m)")
    ax.set_title("Side view, out and back (dots: climb V2 active; x: collision)", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(0.04, 0.78), fontsize=7)
    ax_t.set_xlabel("time (s)")
    ax_t.set_ylabel("altitude (m)")
    ax_t.set_title("Altitude over the mission: take-off, out, back, landing", fontsize=10)
    for a in (ax, ax_t):
        a.grid(alpha=0.3)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return Path(path)
