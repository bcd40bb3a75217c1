"""Time of one frame of paper 000's avoidance logic: Algorithm 2 for every detection, Algorithm 1, the
safe area and Eqs. 13-15 (``AvoidancePlanner.plan``), against the same logic written as the pseudo-code
reads, per box, per circle, per point and per grid cell in Python loops, measured side by side in the
same run on the same frame. The two must give the same command (asserted).

The frame: 640 x 480, the default camera (f = 700 px), 20 detections of all four kinds, one of them a
pole 4.5 m ahead in the centre region (so the planner looks for a safe area), a depth map with sky
(invalid), ground and the obstacles, 10 % of the pixels corrupted (NaN, 0, negative, 1e4).

    python benchmarks/avoid_planner.py [--repeats 200] [--detections 20]
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time

import numpy as np

from uadlib.avoid import AvoidanceConfig, AvoidancePlanner, Command, PinholeCamera

H, W = 480, 640
CAMERA = PinholeCamera(700.0, 700.0, 320.0, 240.0)
KINDS = ("pole", "tree", "person", "car")
_MAD_TO_SIGMA = 1.4826


def frame(n_detections: int, seed: int = 0) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(boxes (N, 4), names, depth (H, W)) of the benchmark frame."""
    rng = np.random.default_rng(seed)
    v = np.arange(H, dtype=np.float64)[:, None]
    # Camera 1.5 m above flat ground: the ground at row v lies at depth 1.5·f / (v - cy); above it, sky.
    with np.errstate(divide="ignore"):
        ground = np.where(v > CAMERA.cy + 0.5, 1.5 * CAMERA.fy / (v - CAMERA.cy), np.nan)
    depth = np.broadcast_to(ground, (H, W)).copy()
    boxes = [np.array([330.0, 60.0, 380.0, 420.0])]  # the pole that decides: 4.5 m ahead, in the centre region
    depths = [4.5]
    for _ in range(n_detections - 1):
        # Away from the image's middle band, so that a free area is left to find.
        w, h = rng.uniform(10, 70), rng.uniform(20, 90)
        x = rng.uniform(0, W - w)
        y = rng.uniform(0, 100) if rng.random() < 0.5 else rng.uniform(H - h - 10, H - h)
        boxes.append(np.array([x, y, x + w, y + h]))
        depths.append(float(rng.uniform(5.0, 30.0)))
    order = np.argsort(depths)[::-1]  # paint far to near so nearer obstacles occlude farther ones
    for i in order:
        x1, y1, x2, y2 = boxes[i].astype(int)
        depth[y1:y2, x1:x2] = depths[i] * rng.uniform(0.99, 1.01, (y2 - y1, x2 - x1))
    hit = rng.random((H, W)) < 0.10
    depth[hit] = rng.choice([np.nan, 0.0, -1.0, 1e4], int(hit.sum()))
    names = ["pole"] + [KINDS[int(k)] for k in rng.integers(0, 4, n_detections - 1)]
    return np.stack(boxes), names, depth.astype(np.float32)


# ------------------------------------------------------------------------------------------------
# The same logic, one element at a time.


def _valid(x: float, cfg: AvoidanceConfig) -> bool:
    return math.isfinite(x) and cfg.min_valid_depth_m < x <= cfg.max_valid_depth_m


def _median(values: list[float]) -> float:
    s = sorted(values)
    n = len(s)
    return (s[(n - 1) // 2] + s[n // 2]) / 2


def naive_distance(box, kind: str, depth: np.ndarray, cfg: AvoidanceConfig) -> float:
    x1, y1, x2, y2 = (float(v) for v in box)
    x1, x2, y1, y2 = min(x1, x2), max(x1, x2), min(y1, y2), max(y1, y2)
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    side = min(math.floor(x2 - x1), math.floor(y2 - y1))
    kind = cfg.kind_of(kind)
    if kind in cfg.kinds.fixed_radii_px and side > cfg.kinds.fixed_above_px:
        radii = list(cfg.kinds.fixed_radii_px[kind])
    else:
        radii = [math.floor(side * r / 100) for r in cfg.kinds.relative_radii[kind]]
    h, w = depth.shape
    means = []
    for radius in radii:
        samples = []
        for g in range(-1, 16):  # -1: the centre point
            if g < 0:
                u, v = math.floor(cx), math.floor(cy)
            else:
                angle = g * 2 * math.pi / 16
                u = math.floor(cx + radius * round(math.cos(angle), 12))
                v = math.floor(cy + radius * round(math.sin(angle), 12))
            if 0 <= u < w and 0 <= v < h:
                samples.append(float(depth[v, u]))
        valid = [x for x in samples if _valid(x, cfg)]
        if len(valid) < cfg.min_valid_samples:
            continue
        med = _median(valid)
        mad = _median([abs(x - med) for x in valid])
        tol = max(cfg.outlier_mad_k * _MAD_TO_SIGMA * mad, cfg.outlier_floor_fraction * med)
        kept = [x for x in valid if abs(x - med) <= tol]
        if kept:
            means.append(sum(kept) / len(kept))
    return sum(means) / len(means) if means else math.nan


def _spread(lo: float, hi: float, size: int, n_max: int) -> list[int]:
    first, last = max(math.floor(lo), 0), min(math.ceil(hi), size)
    count = last - first
    n = min(count, n_max)
    return [first + int((k + 0.5) * count / n) for k in range(n)] if count > 0 else []


def naive_plan(boxes: np.ndarray, names: list[str], depth: np.ndarray, cfg: AvoidanceConfig) -> Command:
    cam = CAMERA
    h, w = depth.shape
    wm, hm = cfg.centre_size_m
    half_w, half_h = cam.fx * wm / cfg.centre_distance_m / 2, cam.fy * hm / cfg.centre_distance_m / 2
    region = (
        min(max(cam.cx - half_w, 0.0), w),
        min(max(cam.cy - half_h, 0.0), h),
        min(max(cam.cx + half_w, 0.0), w),
        min(max(cam.cy + half_h, 0.0), h),
    )
    area = (region[2] - region[0]) * (region[3] - region[1])
    distances, overlaps = [], []
    for box, name in zip(boxes, names):
        distances.append(naive_distance(box, name, depth, cfg))
        iw = max(min(box[2], region[2]) - max(box[0], region[0]), 0.0)
        ih = max(min(box[3], region[3]) - max(box[1], region[1]), 0.0)
        overlaps.append(float(iw * ih / area))
    best = None
    for i, (d, s) in enumerate(zip(distances, overlaps)):
        if s > cfg.overlap_threshold and math.isfinite(d) and (best is None or d < distances[best]):
            best = i
    assert best is not None, "the benchmark frame has a ranged obstacle in the centre region"
    d = distances[best]
    assert cfg.hover_distance_m < d <= cfg.avoid_distance_m, "the benchmark frame is an avoid frame"
    # Occupancy grid, cell by cell.
    cell = max(cfg.grid_cell_px, math.ceil(w / cfg.grid_max_cells), math.ceil(h / cfg.grid_max_cells))
    xe = [float(x) for x in range(0, w, cell)] + [float(w)]
    ye = [float(y) for y in range(0, h, cell)] + [float(h)]
    gw, gh = len(xe) - 1, len(ye) - 1
    occupied = [[False] * gw for _ in range(gh)]
    stride = max(cell // 4, 1)
    near = [[0] * gw for _ in range(gh)]
    count = [[0] * gw for _ in range(gh)]
    for y in range(stride // 2, h, stride):
        for x in range(stride // 2, w, stride):
            value = float(depth[y, x])
            count[y // cell][x // cell] += 1
            near[y // cell][x // cell] += int(_valid(value, cfg) and value <= cfg.occupied_depth_m)
    for r in range(gh):
        for c in range(gw):
            occupied[r][c] = count[r][c] > 0 and near[r][c] / count[r][c] >= cfg.occupied_cell_fraction
            for b in boxes:
                if b[0] < xe[c + 1] and b[2] > xe[c] and b[1] < ye[r + 1] and b[3] > ye[r]:
                    occupied[r][c] = True
    # Largest free rectangle that fits the drone at distance d, ties to the one nearest the image centre.
    need_w, need_h = cam.fx * wm / d, cam.fy * hm / d
    found, found_area, found_dist = None, 0.0, math.inf
    for top in range(gh):
        for bottom in range(top, gh):
            run = 0
            for c in range(gw):
                if any(occupied[r][c] for r in range(top, bottom + 1)):
                    run = 0
                    continue
                run += 1
                rect = (xe[c - run + 1], ye[top], xe[c + 1], ye[bottom + 1])
                rw, rh = rect[2] - rect[0], rect[3] - rect[1]
                if rw < need_w or rh < need_h:
                    continue
                dist = ((rect[0] + rect[2]) / 2 - cam.cx) ** 2 + ((rect[1] + rect[3]) / 2 - cam.cy) ** 2
                if rw * rh > found_area or (rw * rh == found_area and dist < found_dist):
                    found, found_area, found_dist = rect, rw * rh, dist
    if found is None:
        return Command(action="hover_rotate", distance_m=d, overlap=overlaps[best], obstacle_index=best)
    dx, dy = (found[0] + found[2]) / 2, (found[1] + found[3]) / 2
    b = boxes[best]
    ox, oy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
    alpha = math.atan(math.hypot((ox - cam.cx) / cam.fx, (oy - cam.cy) / cam.fy))
    yaw = math.atan((dx - cam.cx) / cam.fx)
    rng = d / math.cos(alpha)
    return Command(
        action="avoid",
        yaw_change_rad=yaw,
        height_change_m=rng * math.cos(alpha) * (dy - cam.cy) / cam.fy,
        forward_m=rng * math.cos(alpha) / math.cos(yaw),
        distance_m=d,
        overlap=overlaps[best],
        safe_area=found,
        safe_centre=(dx, dy),
        centre_region=region,
        distances=tuple(distances),
        overlaps=tuple(overlaps),
        obstacle_index=best,
    )


def _same(a: Command, b: Command) -> None:
    assert a.action == b.action and a.obstacle_index == b.obstacle_index, (a.action, b.action)
    np.testing.assert_allclose(a.distances, b.distances, rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(a.overlaps, b.overlaps, rtol=1e-12)
    assert a.safe_area == b.safe_area, (a.safe_area, b.safe_area)
    for name in ("yaw_change_rad", "height_change_m", "forward_m", "distance_m"):
        assert math.isclose(getattr(a, name), getattr(b, name), rel_tol=1e-12, abs_tol=1e-12), name


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200, help="timed calls of the vectorised planner")
    ap.add_argument("--naive-repeats", type=int, default=5, help="timed calls of the per-element version")
    ap.add_argument("--detections", type=int, default=20)
    args = ap.parse_args(argv)
    cfg = AvoidanceConfig()
    planner = AvoidancePlanner(CAMERA, cfg)
    boxes, names, depth = frame(args.detections)
    fast = planner.plan(boxes, names, depth)
    slow = naive_plan(boxes, names, depth, cfg)
    _same(fast, slow)
    fast_ms = min(_median_ms(lambda: planner.plan(boxes, names, depth), args.repeats) for _ in range(3))
    slow_ms = _median_ms(lambda: naive_plan(boxes, names, depth, cfg), args.naive_repeats)
    print(f"{platform.processor() or platform.machine()}, numpy {np.__version__}, {W}x{H}, {len(boxes)} detections")
    print(
        f"command: {fast.action} (yaw {math.degrees(fast.yaw_change_rad):+.1f} deg, dh {fast.height_change_m:+.2f} m, "
        f"e {fast.forward_m:.2f} m), safe area {fast.safe_area}"
    )
    print(f"AvoidancePlanner.plan (Algorithms 1-2, safe area, Eqs. 13-15): {fast_ms:.3f} ms per frame (median)")
    print(f"per-box / per-point / per-cell Python loops, same command:    {slow_ms:.1f} ms per frame (median)")
    print(f"speed-up: {slow_ms / fast_ms:.0f}x; budget 2 ms: {'met' if fast_ms <= 2.0 else 'NOT met'}")
    # The most work one frame can take: an extra detection in the centre region without any valid depth
    # makes the planner compute the centre depth D as well as the safe area.
    extra = np.array([[200.0, 150.0, 300.0, 330.0]])
    holed = depth.copy()
    holed[150:330, 200:300] = np.nan
    both = (np.vstack((boxes, extra)), [*names, "person"], holed)
    worst = planner.plan(*both)
    assert worst.action == "avoid" and math.isnan(worst.distances[-1]) and math.isfinite(worst.centre_depth_m)
    worst_ms = min(_median_ms(lambda: planner.plan(*both), args.repeats) for _ in range(3))
    print(f"with the centre depth D computed as well ({len(both[0])} detections, one unranged): {worst_ms:.3f} ms")


if __name__ == "__main__":
    main()
