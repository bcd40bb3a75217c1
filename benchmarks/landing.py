"""Landing on a moving platform (paper 004): Tables 7-9 reproduced in simulation, and the figures.

Prints, as markdown:
  * Table 7 (fixed-attitude pixel conversion) and Table 8 (attitude compensation) from the synthetic
    pinhole camera with pixel, range and attitude noise;
  * Table 9 (tracking and landing errors) for every scenario over ``--seeds`` seeds (mean and worst);
  * the ablations: constant-velocity vs constant-acceleration target filter, large target only;
  * the simulation speed (simulated seconds per wall second).
and writes docs/img/landing_*.png (unless ``--no-plots``).

    python benchmarks/landing.py [--seeds 10] [--out docs/img] [--no-plots]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from uadlib.landing import LandingConfig, attitude_compensation_table, attitude_sweep, fixed_attitude_table
from uadlib.sim import landing_scenarios, simulate_landing

COLUMNS = [  # (metric key, header, reduce over seeds)
    ("landed", "landed", "sum"),
    ("landing_error_m", "landing error (m)", "both"),
    ("max_position_tracking_error_m", "max pos. tracking (m)", "both"),
    ("max_speed_tracking_error_mps", "max speed tracking (m/s)", "both"),
    ("max_speed_tracking_error_descent_mps", "max speed tracking, descent (m/s)", "both"),
    ("max_deviation_x_m", "max dev. x / N (m)", "both"),
    ("max_deviation_y_m", "max dev. y / E (m)", "both"),
    ("touchdown_speed_mps", "touchdown speed (m/s)", "mean"),
    ("touchdown_time_s", "time (s)", "mean"),
    ("reacquisitions", "re-acq.", "mean"),
]


def table7() -> None:
    print("\n### Table 7 (fixed attitude, 2.54 m, pixel noise 0.5 px, range noise 5 mm, 200 frames per offset)\n")
    print("| Parameter | True value | Distance max error (m) | paper |")
    print("|---|---|---|---|")
    for row, paper in zip(fixed_attitude_table(), (0.017, 0.0039)):
        print(f"| {row['parameter']} | {row['true_value']} | {row['max_error_m']:.4f} | {paper} |")


def table8(max_deg: float) -> list[dict]:
    roll, pitch = attitude_sweep(max_roll_deg=max_deg, max_pitch_deg=max_deg)
    rows = attitude_compensation_table(roll=roll, pitch=pitch)
    print(f"\n### Table 8 (tilts up to {max_deg:.0f} deg, {rows[0]['frames']} frames; attitude noise 0.2 deg)\n")
    print("| Parameter | Without compensation | With compensation (error reduction) | Eq. 14 per axis | True value |")
    print("|---|---|---|---|---|")
    for r in rows:
        eq14 = f"{r['eq14'][0]:.3f} to {r['eq14'][1]:.3f}" if "eq14" in r else "-"
        print(
            f"| {r['parameter']} | {r['without'][0]:.3f} to {r['without'][1]:.3f} | {r['with'][0]:.3f} to "
            f"{r['with'][1]:.3f} ({r['reduction_pct']:.1f} %) | {eq14} | {r['true_value']} |"
        )
    return rows


def run_seeds(name: str, n: int, config: LandingConfig | None = None) -> tuple[list[dict], float, float]:
    sims, sim_time, wall = [], 0.0, 0.0
    for seed in range(n):
        t0 = time.perf_counter()
        res = simulate_landing(replace(landing_scenarios()[name], seed=seed), config)
        wall += time.perf_counter() - t0
        sim_time += res.log["t"][-1]
        sims.append(res.metrics)
    return sims, sim_time, wall


def _cell(values: np.ndarray, how: str) -> str:
    if how == "sum":
        return f"{int(values.sum())}/{values.size}"
    if how == "mean":
        return f"{np.nanmean(values):.2f}"
    return f"{np.nanmean(values):.3f} / {np.nanmax(values):.3f}"


def table9(seeds: int) -> None:
    print(f"\n### Table 9 per scenario ({seeds} seeds; cells are mean / worst)\n")
    print("| scenario | " + " | ".join(h for _, h, _ in COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 1) + "|")
    total_sim, total_wall = 0.0, 0.0
    for name in landing_scenarios():
        sims, sim_time, wall = run_seeds(name, seeds)
        total_sim, total_wall = total_sim + sim_time, total_wall + wall
        cells = [_cell(np.array([m[k] for m in sims]), how) for k, _, how in COLUMNS]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print(f"\nsimulation speed: {total_sim / total_wall:.1f} simulated s per wall s (100 Hz control)")


def ablations(seeds: int) -> None:
    print(f"\n### Ablations ({seeds} seeds; mean / worst; landing error over the landed runs)\n")
    print("| scenario | configuration | landed | landing error (m) | max pos. tracking (m) |")
    print("|---|---|---|---|---|")
    variants = {
        "constant-acceleration target filter (default)": LandingConfig(),
        "constant-velocity target filter": LandingConfig(target_model="cv", target_process_noise=0.5),
        "slow reference model k_m1 = 1, k_m2 = 2": LandingConfig(k_m1=(1.0, 1.0, 1.0), k_m2=(2.0, 2.0, 2.0)),
        "clipped marker boxes dropped": LandingConfig(reconstruct_truncated=False),
        "large target only": LandingConfig(use_small_marker=False),
    }
    for name in ("nominal", "varying_speed"):
        for label, cfg in variants.items():
            sims, _, _ = run_seeds(name, seeds, cfg)
            landed = np.array([m["landed"] for m in sims])
            err = np.array([m["landing_error_m"] for m in sims])[landed > 0]
            trk = np.array([m["max_position_tracking_error_m"] for m in sims])
            err_cell = _cell(err, "both") if err.size else "-"
            print(f"| {name} | {label} | {_cell(landed, 'sum')} | {err_cell} | {_cell(trk, 'both')} |")


def plot_flight(result, path: Path, plt) -> None:
    """Paper Fig. 18 layout: position and speed tracking, then the N and E deviations."""
    log = result.log
    t = log["t"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for i, (lab, col) in enumerate(zip("xyz", ("C0", "C1", "C2"))):
        ax[0, 0].plot(t, log["ref_position"][:, i], color=col, lw=2, alpha=0.5, label=f"reference {lab}")
        ax[0, 0].plot(t, log["position"][:, i], color=col, ls="--", lw=1, label=f"actual {lab}")
        ax[0, 1].plot(t, log["ref_velocity"][:, i], color=col, lw=2, alpha=0.5)
        ax[0, 1].plot(t, log["velocity"][:, i], color=col, ls="--", lw=1)
    ax[0, 0].set_ylabel("position (m)")
    ax[0, 0].legend(fontsize=7, ncol=3)
    ax[0, 1].set_ylabel("speed (m/s)")
    dev = log["position"][:, :2] - log["marker"]
    for i, lab in enumerate(("x (N)", "y (E)")):
        ax[1, i].plot(t, dev[:, i], color="C3")
        ax[1, i].axhline(0, color="k", lw=0.5)
        ax[1, i].set_ylabel(f"deviation {lab} (m)")
        ax[1, i].set_xlabel("time (s)")
        switch = np.flatnonzero(log["source"])
        if switch.size:
            ax[1, i].axvline(t[switch[0]], color="grey", ls=":", label="switch to small marker")
            ax[1, i].legend(fontsize=7)
    m = result.metrics
    fig.suptitle(
        f"{result.scenario.name}: landing error {m['landing_error_m']:.3f} m, "
        f"max position tracking error {m['max_position_tracking_error_m']:.3f} m"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_scenarios(path: Path, plt) -> None:
    """Horizontal vehicle-to-marker distance against height above the platform, every scenario."""
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for name in landing_scenarios():
        res = simulate_landing(landing_scenarios()[name])
        log = res.log
        dist = np.linalg.norm(log["position"][:, :2] - log["marker"], axis=1)
        ax[0].plot(log["t"], dist, lw=1, label=f"{name} ({res.metrics['landing_error_m']:.3f} m)")
        ax[1].plot(log["position"][:, 2] - res.scenario.platform.height_m, dist, lw=1)
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("horizontal distance to marker (m)")
    ax[0].legend(fontsize=7)
    ax[1].set_xlabel("height above platform (m)")
    ax[1].invert_xaxis()
    ax[1].set_ylim(0, 1.0)
    for a in ax:
        a.axhline(0.12, color="k", ls=":", lw=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_compensation(path: Path, plt) -> None:
    """Paper Fig. 15 layout: height, X and Y without and with attitude compensation while tilting."""
    from uadlib.landing import (
        DownwardCamera,
        compensate_range,
        pixel_to_ground_offset,
        pixel_to_metric_level,
        project_ground_point,
    )

    cam, h, truth = DownwardCamera(), 2.54, np.array([-0.8, 1.22])
    roll, pitch = attitude_sweep(max_roll_deg=12, max_pitch_deg=12)
    t = np.arange(roll.size) / 30.0
    px, _ = project_ground_point(truth, h, roll, pitch, cam)
    rng_m = h / (np.cos(roll) * np.cos(pitch))
    raw, comp = pixel_to_metric_level(px, rng_m, cam), pixel_to_ground_offset(px, h, roll, pitch, cam)
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    ax[0].plot(t, np.degrees(roll), label="roll")
    ax[0].plot(t, np.degrees(pitch), label="pitch")
    ax[0].set_ylabel("attitude (deg)")
    ax[0].legend(fontsize=7)
    series = [
        (rng_m, compensate_range(rng_m, roll, pitch), h, "height (m)"),
        (raw[:, 0], comp[:, 0], truth[0], "X (m)"),
        (raw[:, 1], comp[:, 1], truth[1], "Y (m)"),
    ]
    for a, (before, after, true, lab) in zip(ax[1:], series):
        a.axhline(true, color="C3", label="true")
        a.plot(t, before, color="C0", label="before compensation")
        a.plot(t, after, color="C9", ls="--", label="after compensation")
        a.set_ylabel(lab)
    ax[1].legend(fontsize=7)
    ax[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--out", type=Path, default=Path("docs/img"))
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args()
    table7()
    table8(12.0)
    table9(args.seeds)
    ablations(args.seeds)
    if args.no_plots:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    args.out.mkdir(parents=True, exist_ok=True)
    plot_flight(simulate_landing(landing_scenarios()["nominal"]), args.out / "landing_nominal.png", plt)
    plot_flight(simulate_landing(landing_scenarios()["dropouts"]), args.out / "landing_dropouts.png", plt)
    plot_scenarios(args.out / "landing_scenarios.png", plt)
    plot_compensation(args.out / "landing_compensation.png", plt)
    print(f"\nfigures written to {args.out}/landing_*.png")


if __name__ == "__main__":
    main()
