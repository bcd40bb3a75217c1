"""Top view of an avoidance flight (matplotlib through :mod:`uadlib.core.plotting`: optional, loaded when a
figure is drawn)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uadlib.core.plotting import have_matplotlib, new_figure
from uadlib.sim.flight.loop import FlightResult

# One colour per command of Algorithm 1 (colour-blind-safe, Okabe-Ito).
ACTION_COLOURS = {"continue": "#0072B2", "slow": "#E69F00", "avoid": "#009E73", "hover_rotate": "#D55E00"}
# Bands under the flown path where the executor was committed to a manoeuvre.
_MODE_BANDS = {"leg": "#009E73", "escape": "#D55E00"}
_KIND_COLOURS = {"pole": "0.35", "tree": "#4a8c3a", "person": "#a0522d", "car": "#5060c0", "wall": "0.55"}


def _draw_footprints(ax, result: FlightResult) -> None:
    from matplotlib.patches import Circle, Polygon

    seen: set[str] = set()
    for fp in result.course.footprints:
        label = fp.kind if fp.kind not in seen else None
        seen.add(fp.kind)
        colour = _KIND_COLOURS.get(fp.kind, "0.5")
        a, b = np.asarray(fp.a, np.float64), np.asarray(fp.b, np.float64)
        if np.allclose(a, b):
            ax.add_patch(Circle((a[0], a[1]), fp.radius, color=colour, alpha=0.7, label=label))
            continue
        along = (b - a) / np.linalg.norm(b - a)
        side = np.array([along[1], -along[0]]) * fp.radius
        corners = np.array([a + side, b + side, b - side, a - side])
        ax.add_patch(Polygon(corners, closed=True, color=colour, alpha=0.8, label=label))


def plot_flight(
    results: FlightResult | Sequence[FlightResult], path: str | os.PathLike, title: str = ""
) -> Path | None:
    """Top view (x right, z forward): obstacle footprints, the preset path, the flown path coloured by the
    command of each step, markers where an avoid leg or a hover-and-rotate began, start, goal and any
    collision. Several results of the same course are drawn over each other. Returns the file, or None
    (one warning, no file) without matplotlib."""
    runs = [results] if isinstance(results, FlightResult) else list(results)
    if not runs:
        raise ValueError("plot_flight: needs at least one flight")
    if not have_matplotlib():  # optional (extra [plots]): one warning, no file
        return None
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    course = runs[0].course
    p = course.path
    xs = [r.states[:, 0] for r in runs]
    zs = [r.states[:, 1] for r in runs]
    x_lo = min(min(float(x.min()) for x in xs), -3.0) - 2.0
    x_hi = max(max(float(x.max()) for x in xs), 3.0) + 2.0
    for fp in course.footprints:
        x_lo = min(x_lo, fp.a[0] - fp.radius - 0.5, fp.b[0] - fp.radius - 0.5)
        x_hi = max(x_hi, fp.a[0] + fp.radius + 0.5, fp.b[0] + fp.radius + 0.5)
    z_hi = max(p.goal[1], max(float(z.max()) for z in zs)) + 2.0
    z_lo = min(p.start[1], min(float(z.min()) for z in zs)) - 2.0
    width = 2.5 + 7.0 * (x_hi - x_lo) / (z_hi - z_lo)  # the axes keep metres square; the legend sits beside
    fig = new_figure((min(max(width, 3.0), 10.0) + 2.2, 8.0))
    if fig is None:
        return None
    ax = fig.subplots()
    _draw_footprints(ax, runs[0])
    ax.plot([p.start[0], p.goal[0]], [p.start[1], p.goal[1]], "k--", lw=1.0, label="preset path")
    for r in runs:
        pts = r.states[:, :2]
        segments = np.stack([pts[:-1], pts[1:]], axis=1)
        # Underlay: the steps spent on a committed manoeuvre (an avoid leg, the escape after a hover).
        for mode, colour in _MODE_BANDS.items():
            idx = [i for i, m in enumerate(r.modes) if m == mode]
            if idx:
                ax.add_collection(LineCollection(list(segments[idx]), colors=colour, linewidths=9, alpha=0.25))
        colours = [ACTION_COLOURS[a] for a in r.actions]
        ax.add_collection(LineCollection(list(segments), colors=colours, linewidths=2.2))
        starts = [i for i, (a, prev) in enumerate(zip(r.actions, ["continue", *r.actions[:-1]])) if a != prev]
        for action, marker in (("avoid", "^"), ("hover_rotate", "*")):
            idx = [i for i in starts if r.actions[i] == action]
            if idx:
                ax.plot(pts[idx, 0], pts[idx, 1], marker, ms=10 if marker == "*" else 7, color=ACTION_COLOURS[action],
                        mec="k", mew=0.6, ls="none")  # fmt: skip
        if r.collided:
            ax.plot(pts[-1, 0], pts[-1, 1], "rx", ms=12, mew=2.5)
    ax.plot(*p.start, "ko", ms=6)
    ax.plot(*p.goal, "k*", ms=13, mfc="gold")
    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color=c, lw=2.2, label=a) for a, c in ACTION_COLOURS.items()]
    handles += [
        Line2D([], [], marker="^", color=ACTION_COLOURS["avoid"], mec="k", ls="none", label="avoid leg starts"),
        Line2D(
            [], [], marker="*", color=ACTION_COLOURS["hover_rotate"], mec="k", ms=10, ls="none", label="hover starts"
        ),
    ]
    handles += [
        Line2D([], [], color=_MODE_BANDS["leg"], lw=8, alpha=0.25, label="flying an avoid leg"),
        Line2D([], [], color=_MODE_BANDS["escape"], lw=8, alpha=0.25, label="escape after a hover"),
    ]
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(z_lo, z_hi)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, right)")
    ax.set_ylabel("z (m, forward)")
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)
