"""Regenerate the figures and tables of docs/road.md and docs/stereo.md.

    python benchmarks/road.py                      # both parts, 3 seeds per road run
    python benchmarks/road.py --part road --seeds 5
    python benchmarks/road.py --part stereo

Figures go to docs/img/road_*.png and docs/img/stereo_*.png; the tables are printed as markdown.
Everything is seeded, so a rerun reproduces the numbers (timings excepted).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from uadlib.sim import (
    SENSOR_PRESETS,
    paper_road_scenario,
    plot_road_comparison,
    plot_road_trajectories,
    run_road_scenario,
)
from uadlib.stereo import (
    ChessboardSpec,
    SGBMConfig,
    calibrate_stereo,
    compute_disparity,
    depth_from_disparity,
    detect_stereo_views,
    find_chessboard_corners,
    range_boxes,
    rectification_maps,
    rectify_pair,
)
from uadlib.worlds.stereo_scenes import (
    FrontoParallelBox,
    camera_rays,
    chessboard_texture,
    look_at_board_poses,
    render_board_view,
    render_rectified_pair,
)

IMG = Path(__file__).resolve().parents[1] / "docs" / "img"
SIGNALS = ("speed_kmh", "accel", "jerk", "lateral_accel", "steer_deg", "steer_rate_deg", "yaw_rate_deg")


def road_part(seeds: int) -> None:
    rows = []
    for kmh in (50.0, 70.0):
        first = {}
        for perception in ("clean", "noisy"):
            runs = []
            for seed in range(seeds):
                t0 = time.perf_counter()
                res = run_road_scenario(paper_road_scenario(kmh), perception, seed=seed)
                wall = time.perf_counter() - t0
                runs.append((res, wall))
            first[perception] = runs[0][0]
            rows.append((kmh, perception, runs))
        tag = f"{kmh:.0f}kmh"
        plot_road_comparison(first, IMG / f"road_{tag}.png", f"{kmh:.0f} km/h: clean vs noisy perception (seed 0)")
        plot_road_trajectories(first, IMG / f"road_{tag}_top.png", f"{kmh:.0f} km/h scenario, top view (seed 0)")
    print(f"\n### Road scenarios: mean over {seeds} seeds (peak |x| / standard deviation)\n")
    print(
        "| speed | perception | speed km/h | long. acc. m/s² | jerk m/s³ | lat. acc. m/s² | front wheel deg "
        "| steer rate deg/s | yaw rate deg/s | min clearance m | collisions | MPC ms/step |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for kmh, perception, runs in rows:
        stats = [r.stats() for r, _ in runs]
        cells = []
        for sig in SIGNALS:
            peak = np.mean([s[sig]["peak"] for s in stats])
            std = np.mean([s[sig]["std"] for s in stats])
            cells.append(f"{peak:.2f} / {std:.2f}")
        clearance = min(r.min_clearance for r, _ in runs)
        collisions = sum(r.collided for r, _ in runs)
        ms = np.mean([1e3 * r.solve_time / len(r.t) for r, _ in runs])
        print(
            f"| {kmh:.0f} km/h | {perception} | "
            + " | ".join(cells)
            + f" | {clearance:.2f} | {collisions}/{len(runs)} | {ms:.1f} |"
        )


def noise_sweep(seeds: int) -> None:
    """How the response degrades as the perception gets worse: disparity noise from 0.05 to 0.8 px
    (box jitter 15x that in pixels), the miss rate of the baseline detector."""
    levels = (0.05, 0.15, 0.3, 0.5, 0.8)
    print(f"\n### Perception noise sweep: mean over {seeds} seeds\n")
    print(
        "| speed | disparity σ px | box σ px | long. acc. std | jerk std | lat. acc. std | steer rate std "
        "| yaw rate std | min clearance m | collisions |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kmh in (50.0, 70.0):
        for sd in levels:
            sensor = replace(SENSOR_PRESETS["noisy"], disparity_sigma=sd, pixel_sigma=15 * sd)
            runs = [run_road_scenario(paper_road_scenario(kmh), sensor, seed=seed) for seed in range(seeds)]
            st = [r.stats() for r in runs]
            keys = ("accel", "jerk", "lateral_accel", "steer_rate_deg", "yaw_rate_deg")
            cells = [np.mean([s[k]["std"] for s in st]) for k in keys]
            print(
                f"| {kmh:.0f} km/h | {sd:.2f} | {15 * sd:.1f} | "
                + " | ".join(f"{c:.3f}" for c in cells)
                + f" | {min(r.min_clearance for r in runs):.2f} | {sum(r.collided for r in runs)}/{seeds} |"
            )


def _calibration_demo() -> None:
    size = (640, 480)
    spec = ChessboardSpec(9, 6, 0.03)
    K1 = np.array([[600.0, 0, 320.0], [0, 600.0, 240.0], [0, 0, 1]])
    D1 = np.array([-0.12, 0.03, 0, 0, 0])
    K2 = np.array([[605.0, 0, 325.0], [0, 605.0, 236.0], [0, 0, 1]])
    D2 = np.array([-0.10, 0.02, 0, 0, 0])
    R, _ = cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))
    T = np.array([-0.12, 0.002, 0.001])
    tex = chessboard_texture(spec)
    r1, r2 = camera_rays(K1, D1, size), camera_rays(K2, D2, size)
    left, right = [], []
    for rvec, tvec in look_at_board_poses(spec, 14, np.random.default_rng(0)):
        Rb, _ = cv2.Rodrigues(rvec)
        left.append(render_board_view(tex, r1, rvec, tvec, size))
        right.append(render_board_view(tex, r2, cv2.Rodrigues(R @ Rb)[0], R @ tvec + T, size))
    lp, rp, used = detect_stereo_views(left, right, spec)
    calib = calibrate_stereo(lp, rp, spec, size)
    print("\n### Calibration on rendered views (true f = 600 / 605 px, baseline 120 mm)\n")
    print("| views | f1 px | f2 px | k1 (true -0.12) | k2 (true 0.03) | baseline mm | RMS left / right / stereo px |")
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {len(used)} | {calib.K1[0, 0]:.2f} | {calib.K2[0, 0]:.2f} | {calib.D1[0]:.4f} | {calib.D1[1]:.4f} "
        f"| {1e3 * calib.baseline:.2f} | {calib.rms_left:.3f} / {calib.rms_right:.3f} / {calib.rms_stereo:.3f} |"
    )
    maps = rectification_maps(calib)
    raw_l, raw_r = left[used[3]], right[used[3]]
    rl, rr = rectify_pair(raw_l, raw_r, maps)
    corners = find_chessboard_corners(raw_l, spec)
    vis = cv2.cvtColor(raw_l, cv2.COLOR_GRAY2BGR)
    cv2.drawChessboardCorners(vis, spec.pattern_size, corners.reshape(-1, 1, 2).astype(np.float32), True)
    pair = cv2.cvtColor(np.hstack([rl, rr]), cv2.COLOR_GRAY2BGR)
    for y in range(20, size[1], 40):
        cv2.line(pair, (0, y), (2 * size[0], y), (0, 200, 0), 1)
    # Top: raw left view with the detected corners, raw right view; bottom: the rectified pair, whose
    # rows (green lines) pass through the same board corners in both images.
    top = np.hstack([vis, cv2.cvtColor(raw_r, cv2.COLOR_GRAY2BGR)])
    cv2.imwrite(str(IMG / "stereo_calibration.png"), cv2.resize(np.vstack([top, pair]), (size[0], size[1])))


def _disparity_demo() -> None:
    f, B, size, pp = 600.0, 0.12, (640, 400), (320.0, 200.0)
    box = FrontoParallelBox(4.3, (-0.9, 0.9), (-0.5, 0.7))
    left, right, truth = render_rectified_pair(f, pp, B, size, 11.7, (box,), seed=3)
    disp = compute_disparity(left, right, SGBMConfig(num_disparities=32))
    depth = depth_from_disparity(disp, f, B)
    err = np.abs(depth - truth) / truth
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.4))
    axes[0].imshow(left, cmap="gray")
    axes[0].set_title("left view (box at 4.3 m, wall at 11.7 m)")
    im = axes[1].imshow(disp, cmap="viridis")
    axes[1].set_title("SGBM disparity (px)")
    fig.colorbar(im, ax=axes[1], fraction=0.04)
    im = axes[2].imshow(100 * err, cmap="magma", vmin=0, vmax=5)
    axes[2].set_title("|depth error| (% of depth)")
    fig.colorbar(im, ax=axes[2], fraction=0.04)
    for ax in axes:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(IMG / "stereo_disparity.png", dpi=100)
    plt.close(fig)
    valid = np.isfinite(depth)
    print(
        f"\nDisparity demo: {100 * valid.mean():.1f} % pixels valid, median |depth error| "
        f"{100 * np.nanmedian(err):.2f} % (box {100 * np.nanmedian(err[truth == box.z]):.2f} %)"
    )


def _ranging_table() -> None:
    """A synthetic counterpart of paper 000 Table 4: a car-sized target at 1..10 m seen by the paper 002
    stereo camera in its 1280x720 mode (f = 2.12 mm / 2 µm, scaled: 614.5 px; B = 120 mm)."""
    f = 1060.0 * 1280 / 2208
    B, size, pp = 0.12, (1280, 720), (640.0, 360.0)
    dists = np.arange(1, 11, dtype=float)
    measured = []
    for z in dists:
        car = FrontoParallelBox(z, (-0.3, 1.5), (-0.6, 0.9))
        left, right, _ = render_rectified_pair(f, pp, B, size, 40.0, (car,), seed=int(z))
        depth = depth_from_disparity(compute_disparity(left, right, SGBMConfig(num_disparities=96)), f, B)
        u = pp[0] + f * np.array(car.x_range) / z
        v = pp[1] + f * np.array(car.y_range) / z
        box = np.clip([[u[0], v[0], u[1], v[1]]], 0, [size[0] - 1, size[1] - 1, size[0] - 1, size[1] - 1])
        measured.append(range_boxes(depth, box, f, pp).depth[0])
    measured = np.array(measured)
    paper_car = np.array([0.96, 1.86, 2.85, 3.82, 4.89, 5.86, 6.87, 7.82, 8.86, 9.79])
    print("\n### Synthetic ranging vs paper 000 Table 4 (car)\n")
    print("| true distance m | " + " | ".join(f"{d:.0f}" for d in dists) + " |")
    print("|---" * (len(dists) + 1) + "|")
    print("| this library (rendered, SGBM, box median) | " + " | ".join(f"{m:.2f}" for m in measured) + " |")
    print("| paper 000 Table 4, car (real) | " + " | ".join(f"{m:.2f}" for m in paper_car) + " |")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(dists, 100 * (measured - dists) / dists, "o-", label="rendered pair, SGBM + box median")
    ax.plot(dists, 100 * (paper_car - dists) / dists, "s--", label="paper 000 Table 4 (car, real)")
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("true distance (m)")
    ax.set_ylabel("ranging error (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(IMG / "stereo_ranging.png", dpi=110)
    plt.close(fig)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def stereo_part() -> None:
    _calibration_demo()
    _disparity_demo()
    _ranging_table()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", choices=("all", "road", "stereo"), default="all")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per road run (default 3)")
    args = ap.parse_args()
    IMG.mkdir(parents=True, exist_ok=True)
    if args.part in ("all", "stereo"):
        stereo_part()
    if args.part in ("all", "road"):
        road_part(args.seeds)
        noise_sweep(max(args.seeds - 1, 1))


if __name__ == "__main__":
    main()
