"""The avoidance-flight study of docs/flight.md (paper 000, Sec. 3.3, in closed loop).

    python benchmarks/flight.py                     # 50 courses per setting, 320 x 240 frames
    python benchmarks/flight.py --courses 10 --sgbm-courses 2 --no-figure
    python benchmarks/flight.py --width 640 --height 480 --only truth

Every setting flies the same seeded courses (seeds 0 .. courses - 1). The rows: the ground-truth
detector with the exact depth; the detector's recall swept; the depth's disparity noise swept (with
pixel dropout); a mixed imperfect perception; and SGBM on the rendered pair (fewer courses: it needs
shaded frames, about 10x the cost of the others). Prints one markdown table and the wall time, and
draws the top view of one flight to docs/img/avoid-flight.png. Everything is seeded; reruns repeat
the numbers (timings excepted).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from uadlib.sim.flight.course import CourseConfig, make_course
from uadlib.sim.flight.loop import FlightConfig, FlightResult, simulate_flight
from uadlib.sim.flight.perception import FlightPerception, SGBMDepth, TruthDepth, TruthDetector
from uadlib.worlds.obstacles import StereoRig

IMG = Path(__file__).resolve().parents[1] / "docs" / "img"

CRUISE = CourseConfig()
HIGH = CourseConfig(altitude_m=2.5)

# name -> (perception, course settings); the courses differ only in their cruise altitude.
SETTINGS: dict[str, tuple[FlightPerception, CourseConfig]] = {
    "truth": (FlightPerception(), CRUISE),
    "recall 0.9": (FlightPerception(TruthDetector(recall=0.9)), CRUISE),
    "recall 0.7": (FlightPerception(TruthDetector(recall=0.7)), CRUISE),
    "recall 0.5": (FlightPerception(TruthDetector(recall=0.5)), CRUISE),
    "σ_d 0.25 px, 10 % dropout": (FlightPerception(depth=TruthDepth(0.25, 0.1)), CRUISE),
    "σ_d 0.5 px, 10 % dropout": (FlightPerception(depth=TruthDepth(0.5, 0.1)), CRUISE),
    "σ_d 1 px, 10 % dropout": (FlightPerception(depth=TruthDepth(1.0, 0.1)), CRUISE),
    "mixed: recall 0.8, jitter 5 %, 0.2 FP/frame, σ_d 0.25 px, 5 % dropout": (
        FlightPerception(TruthDetector(recall=0.8, box_jitter=0.05, false_positives=0.2), TruthDepth(0.25, 0.05)),
        CRUISE,
    ),
    "truth, cruise at 2.5 m (above people)": (FlightPerception(), HIGH),
    "SGBM depth, no texture mask": (FlightPerception(depth=SGBMDepth(min_texture=0.0)), CRUISE),
    "SGBM depth (the pipeline's)": (FlightPerception(depth=SGBMDepth()), CRUISE),
}


def _fly(args: tuple[str, int, int, int]) -> FlightResult:
    name, seed, width, height = args
    perception, course = SETTINGS[name]
    config = FlightConfig(rig=StereoRig().scaled(width, height), seed=seed)
    return simulate_flight(make_course(seed, course), perception, config)


def run_setting(name: str, seeds: range, width: int, height: int, jobs: int) -> tuple[list[FlightResult], float]:
    t0 = time.perf_counter()
    tasks = [(name, s, width, height) for s in seeds]
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            results = list(pool.map(_fly, tasks))
    else:
        results = [_fly(t) for t in tasks]
    return results, time.perf_counter() - t0


def _fmt(v: float, digits: int = 2) -> str:
    return "–" if not math.isfinite(v) else f"{v:.{digits}f}"


def table_row(name: str, results: list[FlightResult], wall_s: float) -> str:
    ms = [r.metrics() for r in results]
    n = len(ms)
    goal = sum(m["outcome"] == "goal" for m in ms)
    coll = sum(m["collided"] for m in ms)
    stuck = sum(m["outcome"] == "stuck" for m in ms)
    clear = np.array([m["min_clearance_m"] for m in ms])
    detour = [m["detour"] for m in ms if m["outcome"] == "goal"]
    lateral = [m["max_lateral_m"] for m in ms]
    per_flight = {a: np.mean([m["commands"][a] for m in ms]) for a in ("continue", "slow", "avoid", "hover_rotate")}
    steps = np.mean([m["steps"] for m in ms])
    time_s = np.mean([m["time_s"] for m in ms if m["outcome"] == "goal"]) if goal else math.nan
    cmds = " / ".join(f"{per_flight[a]:.1f}" for a in per_flight)
    return (
        f"| {name} | {n} | {goal} | {coll} | {stuck} | {np.mean([m['completion'] for m in ms]):.3f} "
        f"| {_fmt(float(clear.min()))} / {_fmt(float(np.median(clear)))} "
        f"| {_fmt(float(np.mean(detour)) if detour else math.nan, 3)} | {np.mean(lateral):.2f} | {cmds} "
        f"| {steps:.0f} | {_fmt(time_s, 1)} | {wall_s:.0f} |"
    )


HEADER = (
    "| perception | flights | goal | collisions | stuck | completion | min clearance m (worst / median) "
    "| detour (goal flights) | max lateral m | commands per flight (continue / slow / avoid / hover) "
    "| steps | flight time s | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def pick_figure_flight(results: list[FlightResult]) -> FlightResult:
    """The first flight with a wall, an avoid and a hover (else the one with the most avoid commands)."""
    for r in results:
        acts = set(r.actions)
        if r.course.has_wall and {"avoid", "hover_rotate"} <= acts:
            return r
    return max(results, key=lambda r: r.actions.count("avoid"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--courses", type=int, default=50, help="courses per setting (default 50)")
    ap.add_argument("--sgbm-courses", type=int, default=8, help="courses for the SGBM row (default 8; 0 skips it)")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--only", nargs="*", default=None, help="run only these settings (names as in the table)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--json", type=Path, default=None, help="write every flight's summary here")
    ap.add_argument("--no-figure", action="store_true")
    args = ap.parse_args()
    names = list(SETTINGS) if args.only is None else args.only
    unknown = [n for n in names if n not in SETTINGS]
    if unknown:
        raise SystemExit(f"unknown settings {unknown}; choose from {list(SETTINGS)}")
    t_all = time.perf_counter()
    rows, summaries, figure = [], [], None
    for name in names:
        n = args.sgbm_courses if SETTINGS[name][0].needs_images else args.courses
        if n <= 0:
            continue
        results, wall_s = run_setting(name, range(n), args.width, args.height, args.jobs)
        rows.append(table_row(name, results, wall_s))
        summaries += [{"setting": name, **r.summary()} for r in results]
        print(f"{name}: {wall_s:.0f} s", flush=True)
        if name == "truth":
            figure = pick_figure_flight(results)
    total = time.perf_counter() - t_all
    print(f"\n### Avoidance flights, {args.width} x {args.height} frames, course seeds 0 .. n - 1\n")
    print(HEADER)
    for row in rows:
        print(row)
    print(f"\nTotal wall time {total:.0f} s ({args.jobs} process{'es' if args.jobs > 1 else ''}).")
    if args.json is not None:
        args.json.write_text(json.dumps(summaries, indent=1, default=float))
    if figure is not None and not args.no_figure:
        from uadlib.sim.flight.plots import plot_flight

        IMG.mkdir(parents=True, exist_ok=True)
        m = figure.metrics()
        title = (
            f"course seed {figure.course.seed}, truth perception: {m['outcome']}, "
            f"min clearance {m['min_clearance_m']:.2f} m, detour {m['detour']:.3f}"
        )
        plot_flight(figure, IMG / "avoid-flight.png", title)
        print(f"figure: course seed {figure.course.seed} -> {IMG / 'avoid-flight.png'}")


if __name__ == "__main__":
    main()
