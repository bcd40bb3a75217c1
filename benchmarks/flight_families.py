"""Candidate hard-course families, flown before one is kept (docs/flight.md, "Families tried and dropped").

    python benchmarks/flight_families.py --families first onpath wide gap2 dense --courses 40 --jobs 2
    python benchmarks/flight_families.py --families first --courses 22 --depth SGBM
    python benchmarks/flight_families.py --families long --courses 12 --depth SGBM

Each family is a ``CourseConfig`` drawn as ``make_course`` draws the hard suite's, seeds 0 .. courses - 1.
Every course is flown with no detector (robust mode; with no detection both modes take the same branch,
apart from robust mode's blind rule) and with true boxes at recall 1.0 in paper and in robust mode.
Prints the goal counts and, per mode, the goal rate with the boxes minus the rate without, in points.
``dense`` is the family the hard suite keeps (``HARD_FAMILIES``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from flight import NO_DETECTOR, study_perception  # noqa: E402

from uadlib.sim.flight.course import HARD_FAMILIES, CourseConfig, make_course  # noqa: E402
from uadlib.sim.flight.loop import FlightConfig, drone_planner_config, simulate_flight  # noqa: E402
from uadlib.worlds.obstacles import StereoRig  # noqa: E402

# the hard suite's first clutter family: fewer obstacles, half of them near the path, in a wider band
_FIRST = dataclasses.replace(
    HARD_FAMILIES[0].config,
    n_obstacles=(18, 24),
    on_path_fraction=0.5,
    near_path_m=1.5,
    half_width_m=4.0,
    placement_tries=200,
)
FAMILIES: dict[str, CourseConfig] = {
    "first": _FIRST,
    "long": dataclasses.replace(_FIRST, length_m=51.0, n_obstacles=(36, 48), placement_tries=300),
    "onpath": dataclasses.replace(_FIRST, on_path_fraction=0.6, near_path_m=0.6),
    "wide": dataclasses.replace(_FIRST, n_obstacles=(26, 32), half_width_m=6.0, placement_tries=400),
    "gap2": dataclasses.replace(_FIRST, min_gap_m=2.0, n_obstacles=(16, 22), placement_tries=400),
    "dense": HARD_FAMILIES[0].config,
}
BOXES = "true boxes, recall 1.0"
ROWS = ((NO_DETECTOR, "robust"), (BOXES, "paper"), (BOXES, "robust"))  # (the study's detector row, mode)


def fly(task: tuple[str, int, str, str, str]) -> tuple[str, str, str, str]:
    family, seed, detector, mode, depth = task
    config = FlightConfig(rig=StereoRig().scaled(320, 240), seed=seed)
    planner = dataclasses.replace(drone_planner_config(config.limits), mode=mode)
    perception = study_perception(detector, None, depth)
    result = simulate_flight(make_course(seed, FAMILIES[family]), perception, config, planner)
    return family, detector, mode, result.outcome


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", nargs="+", choices=sorted(FAMILIES), default=sorted(FAMILIES))
    ap.add_argument("--courses", type=int, default=40)
    ap.add_argument("--depth", choices=("exact", "SGBM"), default="exact")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    tasks = [(f, s, d, m, args.depth) for f in args.families for s in range(args.courses) for d, m in ROWS]
    goals: Counter[tuple[str, str, str]] = Counter()
    with ProcessPoolExecutor(args.jobs) as pool:
        for family, detector, mode, outcome in pool.map(fly, tasks):
            goals[(family, detector, mode)] += outcome == "goal"
    n = args.courses
    print(f"{args.depth} depth, course seeds 0-{n - 1}: goals with no detector / true boxes (paper, robust)")
    for f in args.families:
        none, paper, robust = (goals[(f, d, m)] for d, m in ROWS)
        print(
            f"{f}: {none}/{n} / {paper}/{n}, {robust}/{n}; gaps {100 * (paper - none) / n:.0f} (paper) and "
            f"{100 * (robust - none) / n:.0f} (robust) points"
        )


if __name__ == "__main__":
    main()
