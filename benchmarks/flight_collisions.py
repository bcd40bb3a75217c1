"""What the collisions of one row of the detector study hit (docs/flight.md, "The hard suite").

    python benchmarks/flight_collisions.py --suite hard --depth exact --detector "no detector (recall 0)"
    python benchmarks/flight_collisions.py --suite hard --depth exact --detector "true boxes, recall 1.0" --mode paper

Flies the row's courses again (seeds 0 .. courses - 1, or ``--seeds``; the flights are deterministic,
so they are the study's flights) and prints, for every collision, the obstacle nearest the drone's body when it
happened, its bearing from the camera's axis (the camera sees ±24.5° at the study's rig), what the
executor was flying (the preset path, an avoid leg, an escape leg after hover-and-rotate, a hover),
the hover-and-rotate and avoid commands before it, and the command of the last frame; then a summary
by obstacle kind and by whether the obstacle was in view.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from flight import ROOT, STUDY_DEPTHS, STUDY_DETECTORS, STUDY_MODES, TRAINED, study_flight, study_model  # noqa: E402

from uadlib.sim.flight.course import SUITES  # noqa: E402
from uadlib.sim.flight.loop import FlightResult, wrap_angle  # noqa: E402
from uadlib.worlds.obstacles import StereoRig  # noqa: E402

FLYING = {"path": "on the preset path", "leg": "on an avoid leg", "escape": "on an escape leg", "hover": "hovering"}


def what_was_hit(result: FlightResult) -> dict:
    """The obstacle nearest the body at the end of a collision flight, its bearing (degrees, positive to
    the right of the camera's axis), the executor's mode and the commands flown before."""
    x, z, altitude, yaw = result.states[-1]
    point = np.array([[x, altitude, z]])  # world (x, y up, z)
    obstacles = result.course.obstacles
    nearest = obstacles[int(np.argmin([float(ob.clearance(point).min()) for ob in obstacles]))]
    bearing = math.degrees(wrap_angle(math.atan2(nearest.x - x, nearest.z - z) - yaw))
    actions = Counter(c.action for c in result.commands)
    return {
        "kind": nearest.kind,
        "bearing_deg": bearing,
        "executor": result.modes[-1],
        "hover_rotate": actions["hover_rotate"],
        "avoid": actions["avoid"],
        "last": result.commands[-1].action if result.commands else "",
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", choices=SUITES, default="hard")
    ap.add_argument("--depth", choices=STUDY_DEPTHS, default="exact")
    ap.add_argument("--detector", choices=STUDY_DETECTORS, default=STUDY_DETECTORS[0])
    ap.add_argument("--mode", choices=STUDY_MODES, default="robust")
    ap.add_argument("--courses", type=int, default=50)
    ap.add_argument("--seeds", type=int, nargs="+", default=None, help="only these course seeds (default: all)")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--model", default=str(ROOT / "weights" / "uad-yolov8-flight.pt"))
    ap.add_argument("--export-dir", type=Path, default=ROOT / "runs" / "flight-study")
    args = ap.parse_args(argv)
    model = study_model(args.model, args.width, args.height, args.export_dir) if args.detector == TRAINED else None
    rig = StereoRig().scaled(args.width, args.height)
    half_view = math.degrees(math.atan2(rig.cx, rig.fx))
    outcomes: Counter[str] = Counter()
    hits = []
    seeds = args.seeds if args.seeds is not None else list(range(args.courses))
    for seed in seeds:
        row = (args.suite, args.depth, args.detector, args.mode, seed, args.width, args.height, model)
        result = study_flight(*row)
        outcomes[result.outcome] += 1
        if result.outcome == "collision":
            hit = {"seed": seed, **what_was_hit(result)}
            hits.append(hit)
            print(
                f"seed {seed}: {hit['kind']} at bearing {hit['bearing_deg']:+.0f}°, "
                f"{FLYING.get(hit['executor'], hit['executor'])}, after {hit['hover_rotate']} hover_rotate and "
                f"{hit['avoid']} avoid commands, last command {hit['last']}",
                flush=True,
            )
    in_view = sum(abs(h["bearing_deg"]) <= half_view for h in hits)
    print(
        f"\n{args.suite} suite, {args.depth} depth, {args.mode} mode, {args.detector}: "
        + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
        + f" of {len(seeds)}; collisions with {dict(Counter(h['kind'] for h in hits))}; "
        f"{in_view} with the obstacle in view (|bearing| <= {half_view:.1f}°), {len(hits) - in_view} beside or "
        f"behind; {sum(h['hover_rotate'] > 0 for h in hits)} after at least one hover_rotate"
    )


if __name__ == "__main__":
    main()
