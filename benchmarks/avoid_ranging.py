"""Ranging error of paper 000's adaptive distance detection (Algorithm 2) against the box-median
ranging of ``uadlib.stereo.box_depths`` and the plain depth at the box's centre pixel, on rendered
stereo pairs with SGBM depth (the setting of Table 4).

Rig: 640 x 480, f = 700 px, B = 0.12 m (``uadlib.worlds.obstacles``); one obstacle straight ahead
with its nearest surface at 1, 2, ..., 10 m (the scenes of tests/avoid/test_avoid_accuracy.py); the
frame's ground-truth box; the truth is the frame's ``ranges`` (minimum true depth over the obstacle's
pixels). Columns: signed error in percent on the clean SGBM depth and on a copy with 10 % of the
pixels set to NaN, 0, -1 or 1e4 ("inval." where the method returns no valid value).

    python benchmarks/avoid_ranging.py [--p1 24 --p2 96] [--block 5]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from uadlib.avoid import AvoidanceConfig, adaptive_distances, valid_depths
from uadlib.stereo import SGBMConfig, box_depths, compute_disparity, depth_from_disparity
from uadlib.worlds.obstacles import Pose, StereoRig, car, person, pole, render_stereo, tree

RIG = StereoRig(width=640, height=480, focal_px=700.0, baseline_m=0.12)
KINDS = ("pole", "tree", "person", "car")
CORRUPTION = (np.nan, 0.0, -1.0, 1e4)


def scene(kind: str, distance: float):
    """The obstacle with its nearest surface ``distance`` ahead, the camera at that surface's height."""
    if kind == "pole":
        return [pole(0.0, distance + 0.08, radius=0.08)], Pose(altitude=1.5)
    if kind == "tree":
        return [tree(0.0, distance + 2.0, height=7.0, crown_radius=2.0)], Pose(altitude=4.6)
    if kind == "person":
        return [person(0.0, distance + 0.72 * 0.22, radius=0.22)], Pose(altitude=1.2)
    return [car(0.0, distance + 2.2, length=4.4)], Pose(altitude=0.6)


def corrupt(depth: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = depth.copy()
    hit = rng.random(depth.shape) < fraction
    out[hit] = rng.choice(CORRUPTION, int(hit.sum()))
    return out


def centre_pixel(depth: np.ndarray, box: np.ndarray, config: AvoidanceConfig) -> float:
    """The depth under the box centre, NaN when it is not a valid measurement."""
    u, v = int(math.floor((box[0] + box[2]) / 2)), int(math.floor((box[1] + box[3]) / 2))
    value = np.float64(depth[v, u])
    return float(value) if valid_depths(value, config) else math.nan


def estimates(depth: np.ndarray, box: np.ndarray, kind: str, config: AvoidanceConfig) -> tuple[float, ...]:
    return (
        float(adaptive_distances(box[None], [kind], depth, config)[0]),
        float(box_depths(depth, box[None])[0][0]),
        centre_pixel(depth, box, config),
    )


def _cell(estimate: float, truth: float) -> str:
    return f"{100 * (estimate / truth - 1):+7.1f}" if math.isfinite(estimate) else "  inval."


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--p1", type=int, default=24, help="SGBM P1 (default 8·cn for colour images)")
    ap.add_argument("--p2", type=int, default=96, help="SGBM P2 (default 32·cn)")
    ap.add_argument("--block", type=int, default=5)
    ap.add_argument("--opencv-penalties", action="store_true", help="use OpenCV's 8·cn·b², 32·cn·b² instead")
    args = ap.parse_args(argv)
    p1, p2 = (None, None) if args.opencv_penalties else (args.p1, args.p2)
    sgbm = SGBMConfig(num_disparities=96, block_size=args.block, p1=p1, p2=p2)
    config = AvoidanceConfig()
    penalties = sgbm.penalties(3)
    print(
        f"SGBM: {sgbm.num_disparities} disparities, block {sgbm.block_size}, P1 {penalties[0]}, P2 {penalties[1]}, "
        f"{sgbm.mode}; rig {RIG.width}x{RIG.height}, f {RIG.focal_px:.0f} px, B {RIG.baseline_m} m"
    )
    print("error % of the estimate against the true distance; clean SGBM depth | 10 % of the pixels corrupted")
    header = f"{'kind':<7}{'d (m)':>6}{'truth':>8} |{'Alg. 2':>8}{'median':>8}{'centre':>8} |"
    print(header + f"{'Alg. 2':>8}{'median':>8}{'centre':>8}")
    worst: dict[tuple[str, bool, bool], float] = {}
    for kind in KINDS:
        for d in range(1, 11):
            obstacles, pose = scene(kind, float(d))
            frame = render_stereo(obstacles, RIG, pose, seed=d)
            depth = depth_from_disparity(compute_disparity(frame.left, frame.right, sgbm), RIG.focal_px, RIG.baseline_m)
            i = frame.kinds.index(kind)
            box, truth = frame.boxes[i], float(frame.ranges[i])
            clean = estimates(depth, box, kind, config)
            broken = estimates(corrupt(depth, 0.10, seed=d), box, kind, config)
            row = f"{kind:<7}{d:>6}{truth:>8.3f} |" + "".join(_cell(e, truth) for e in clean) + " |"
            print(row + "".join(_cell(e, truth) for e in broken))
            for values, corrupted in ((clean, False), (broken, True)):
                for method, e in zip(("Alg. 2", "median", "centre"), values):
                    err = abs(e / truth - 1) if math.isfinite(e) else math.inf
                    key = (method, corrupted, d > 8)
                    worst[key] = max(worst.get(key, 0.0), err)
    print("\nworst |error| over the four kinds (inf: some estimate invalid)")
    for method in ("Alg. 2", "median", "centre"):
        parts = [
            f"{'corrupted' if c else 'clean'} {'9-10 m' if far else '1-8 m'} {100 * worst[(method, c, far)]:.1f} %"
            for c in (False, True)
            for far in (False, True)
        ]
        print(f"  {method:<7} " + ", ".join(parts))


if __name__ == "__main__":
    main()
