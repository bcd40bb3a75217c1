"""Figures of the road simulation (matplotlib, imported only when a figure is drawn)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from uadlib.core.plotting import new_figure
from uadlib.sim.road.loop import RoadSimResult

_PANELS = (
    ("speed_kmh", "speed (km/h)"),
    ("lateral_accel", "lateral acceleration (m/s²)"),
    ("steer_deg", "front-wheel angle (deg)"),
    ("yaw_rate_deg", "yaw rate (deg/s)"),
)


def plot_road_comparison(results: Mapping[str, RoadSimResult], path: str | os.PathLike, title: str = "") -> Path | None:
    """Paper 002's comparison (its Figs. 8-9): speed, lateral acceleration, front-wheel angle and yaw rate
    over time, one line per perception input."""
    fig = new_figure((8, 9))
    if fig is None:  # no matplotlib: one warning, no file
        return None
    axes = fig.subplots(4, 1, sharex=True)
    for label, res in results.items():
        series = res.series()
        for ax, (key, name) in zip(axes, _PANELS):
            ax.plot(res.t, series[key], label=label, lw=1.2)
            ax.set_ylabel(name)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right")
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_road_trajectories(
    results: Mapping[str, RoadSimResult], path: str | os.PathLike, title: str = ""
) -> Path | None:
    """Top view: lanes, the host's paths and the obstacle cars' tracks, with markers every 4 s."""
    fig = new_figure((11, 3.2))
    if fig is None:  # no matplotlib: one warning, no file
        return None
    first = next(iter(results.values()))
    road = first.scenario.road
    ax = fig.subplots()
    x_max = max(float(r.states[:, 0].max()) for r in results.values()) + 10
    y_lo, y_hi = road.bounds
    for y in np.arange(y_lo, y_hi + 1e-9, road.lane_width):
        ax.axhline(y, color="0.4", lw=1.0, ls="-" if y in (y_lo, y_hi) else "--")
    marks = slice(None, None, max(int(round(4.0 / (first.t[1] - first.t[0]))), 1))
    for label, res in results.items():
        (line,) = ax.plot(res.states[:, 0], res.states[:, 1], lw=1.5, label=f"host, {label}")
        # Same instants as the obstacle markers, so positions can be matched in time.
        ax.plot(res.states[marks, 0], res.states[marks, 1], "o", ms=3, color=line.get_color())
    for j, ob in enumerate(first.scenario.obstacles):
        c = first.obstacle_centres[:, j]
        keep = c[:, 0] <= x_max
        name = "stopped car" if ob.speed == 0 else f"car at {ob.speed * 3.6:.0f} km/h"
        (track,) = ax.plot(c[keep, 0], c[keep, 1], "-", lw=4, alpha=0.2)
        m = c[marks][c[marks][:, 0] <= x_max]
        ax.plot(m[:, 0], m[:, 1], "s", ms=7, color=track.get_color(), label=name)
    ax.set_xlim(-5, x_max)
    ax.set_ylim(y_lo - 1, y_hi + 1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, ncol=3, loc="upper left")
    if title:
        ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)
