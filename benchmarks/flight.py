"""The avoidance-flight studies of docs/flight.md (paper 000, Sec. 3.3, in closed loop).

    python benchmarks/flight.py                     # the perception sweep: 50 courses per setting, 320 x 240
    python benchmarks/flight.py --courses 10 --sgbm-courses 2 --no-figure
    python benchmarks/flight.py --width 640 --height 480 --only truth
    python benchmarks/flight.py --suite hard --courses 50 --jobs 2 --out runs/flight-hard.jsonl
    python benchmarks/flight.py --suite both --courses 50 --jobs 2 --out runs/flight-study.jsonl

With ``--suite hard|standard|both``: the detector study (``detector_study``) on that suite's
courses: no detector, true boxes at recall 0.5 / 0.9 / 1.0 and the trained detector, each in
Algorithm 1's "paper" and "robust" modes, each with exact depth (the detector the only imperfect
part) and with SGBM depth (the pipeline's; ``--depths`` picks). Without ``--suite``: the perception
sweep below on the standard courses.

Every setting flies the same seeded courses (seeds 0 .. courses - 1). The rows: the ground-truth
detector with the exact depth; the detector's recall swept; the depth's disparity noise swept (with
pixel dropout); a mixed imperfect perception; and SGBM on the rendered pair (fewer courses: it needs
shaded frames, about 10x the cost of the others). Prints one markdown table and the wall time, and
draws the top view of one flight to docs/img/avoid-flight.png. Everything is seeded; reruns repeat
the numbers (timings excepted).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from uadlib.sim.flight.course import SUITES, CourseConfig, make_course
from uadlib.sim.flight.loop import FlightConfig, FlightResult, drone_planner_config, simulate_flight
from uadlib.sim.flight.perception import FlightPerception, ImageDetector, SGBMDepth, TruthDepth, TruthDetector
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
    if any(a == "--suite" or a.startswith("--suite=") for a in sys.argv[1:]):
        detector_study()
        return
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


# ---------------------------------------------------------------------------------------------
# The detector study (--suite): does the detector change the outcome? Each row with exact depth (the
# detector the only imperfect part) and with SGBM depth (the pipeline's).

ROOT = Path(__file__).resolve().parents[1]
NO_DETECTOR = "no detector (recall 0)"
TRAINED = "trained detector"
STUDY_DETECTORS = (NO_DETECTOR, "true boxes, recall 0.5", "true boxes, recall 0.9", "true boxes, recall 1.0", TRAINED)
STUDY_MODES = ("paper", "robust")
STUDY_DEPTHS = ("exact", "SGBM", "SGBM grey")  # "SGBM grey": uad-avoid's sgbm.grey lever
_MODELS: dict[str, object] = {}  # per worker process: the loaded ONNX detector


def study_perception(detector: str, model: str | None, depth: str = "SGBM") -> FlightPerception:
    """The perception of one row: true boxes at a recall (0: none) or the exported model, with exact,
    SGBM or grey-matched SGBM depth."""
    source = TruthDepth() if depth == "exact" else SGBMDepth(grey=depth == "SGBM grey")
    if detector == TRAINED:
        if model is None:
            raise ValueError("the trained-detector row needs an ONNX model")
        if model not in _MODELS:
            from uadlib.runtime import Detector  # onnxruntime loads only when the model flies

            _MODELS[model] = Detector(model, threads=1)
        return FlightPerception(ImageDetector(_MODELS[model], TRAINED), source)  # type: ignore[arg-type]
    recall = 0.0 if detector == NO_DETECTOR else float(detector.rsplit(" ", 1)[1])
    return FlightPerception(TruthDetector(recall=recall), source)


def study_flight(
    suite: str, depth: str, detector: str, mode: str, seed: int, width: int, height: int, model: str | None
) -> FlightResult:
    """One flight of the study: course ``seed`` of ``suite``, one row's perception, Algorithm 1 in ``mode``."""
    config = FlightConfig(rig=StereoRig().scaled(width, height), seed=seed)
    planner = dataclasses.replace(drone_planner_config(config.limits), mode=mode)
    perception = study_perception(detector, model, depth)
    return simulate_flight(make_course(seed, suite=suite), perception, config, planner)


def fly_study(task: tuple[str, str, str, str, int, int, int, str | None]) -> dict:
    """One flight of the study: (suite, depth, detector, mode, seed, width, height, model) -> its JSON record."""
    suite, depth, detector, mode, seed, width, height, model = task
    t0 = time.perf_counter()
    result = study_flight(*task)
    course = result.course
    return {
        "suite": suite,
        "depth": depth,
        "detector": detector,
        "mode": mode,
        "width": width,
        "height": height,
        "family": course.family,
        "course": course_digest(course),
        "wall_s": round(time.perf_counter() - t0, 1),
        **result.summary(),
    }


def course_digest(course) -> str:
    """A short fingerprint of a course's obstacles: a record flown on a course drawn differently since
    (another family, changed sizes or positions) no longer matches it."""
    import hashlib

    return hashlib.sha1(repr(course.obstacles).encode()).hexdigest()[:12]


def _depth(r: dict) -> str:
    return str(r.get("depth", "SGBM"))  # the records from before the exact-depth rows flew SGBM


def _key(r: dict) -> tuple:
    return (r["suite"], _depth(r), r["detector"], r["mode"], int(r["seed"]), int(r["width"]), int(r["height"]))


def load_records(path: Path | None) -> list[dict]:
    """The flights already written to ``path`` (JSON lines; a cut-off last line is skipped)."""
    if path is None or not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def study_model(model: str | None, width: int, height: int, export_dir: Path) -> str | None:
    """An ONNX file for the trained-detector row: ``model`` itself when it is one, else the checkpoint
    exported at the flight's frame size (reused when already there); None without a model."""
    if model is None:
        return None
    if model.endswith(".onnx"):
        return model
    out = export_dir / f"{Path(model).stem}-{height}x{width}.onnx"
    if not out.exists():
        import warnings

        from uadlib.export import export_detector

        export_dir.mkdir(parents=True, exist_ok=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            export_detector(model, out, imgsz=(height, width))
    return str(out)


def _flights(records: list[dict], suite: str, depth: str, mode: str, detector: str) -> list[dict]:
    return [
        r
        for r in records
        if r["suite"] == suite and _depth(r) == depth and r["mode"] == mode and r["detector"] == detector
    ]


def study_rows(records: list[dict], suite: str, depth: str) -> list[str]:
    """Markdown rows (mode, detector) of one suite and depth: goal / collision / stuck and the clearances."""
    rows = []
    for mode in STUDY_MODES:
        for det in STUDY_DETECTORS:
            rs = _flights(records, suite, depth, mode, det)
            if not rs:
                continue
            n = len(rs)
            rate = {o: 100.0 * sum(r["outcome"] == o for r in rs) / n for o in ("goal", "collision", "stuck")}
            clear = np.array([r["min_clearance_m"] for r in rs], np.float64)
            avoid = np.mean([r["commands"]["avoid"] for r in rs])
            fams = sorted({r["family"] for r in rs})
            by_family = ", ".join(
                f"{f} {sum(r['outcome'] == 'goal' for r in rs if r['family'] == f)}/{sum(r['family'] == f for r in rs)}"
                for f in fams
            )
            rows.append(
                f"| {mode} | {det} | {n} | {rate['goal']:.0f} % | {rate['collision']:.0f} % | {rate['stuck']:.0f} % "
                f"| {_fmt(float(clear.min()))} / {_fmt(float(np.median(clear)))} | {avoid:.1f} | {by_family} |"
            )
    return rows


def study_header(depth: str) -> str:
    return (
        f"| mode | detector ({depth} depth) | flights | goal | collision | stuck "
        "| min clearance m (worst / median) | avoid commands per flight | goals by family |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )


def study_gaps(records: list[dict], suite: str, depth: str) -> list[str]:
    """Per mode: goal rate with true boxes at recall 1.0 minus the rate with no detector, in points, on
    the course seeds both rows have flown."""
    out = []
    for mode in STUDY_MODES:
        none = {int(r["seed"]): r for r in _flights(records, suite, depth, mode, NO_DETECTOR)}
        boxes = {int(r["seed"]): r for r in _flights(records, suite, depth, mode, "true boxes, recall 1.0")}
        seeds = sorted(set(none) & set(boxes))
        if not seeds:
            continue
        rate = [100.0 * sum(rows[s]["outcome"] == "goal" for s in seeds) / len(seeds) for rows in (none, boxes)]
        out.append(
            f"{suite}, {depth} depth, {mode} mode: goal rate with true boxes minus no detector = "
            f"{_fmt(rate[1] - rate[0], 0)} points ({len(seeds)} courses)"
        )
    return out


def detector_study(argv: list[str] | None = None) -> None:
    """``--suite``: the detector study, resumable from its JSON-lines file (``--out``)."""
    ap = argparse.ArgumentParser(description="the detector study of docs/flight.md (see the module doc)")
    ap.add_argument("--suite", choices=(*SUITES, "both"), required=True)
    ap.add_argument("--courses", type=int, default=50, help="course seeds 0 .. courses - 1 per suite (default 50)")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--modes", nargs="+", choices=STUDY_MODES, default=list(STUDY_MODES))
    ap.add_argument("--detectors", nargs="+", choices=STUDY_DETECTORS, default=list(STUDY_DETECTORS))
    ap.add_argument("--depths", nargs="+", choices=STUDY_DEPTHS, default=["exact", "SGBM"])
    ap.add_argument(
        "--model",
        default=str(ROOT / "weights" / "uad-yolov8-flight.pt"),
        help="checkpoint (exported to ONNX at the frame size) or .onnx for the trained row",
    )
    ap.add_argument("--export-dir", type=Path, default=ROOT / "runs" / "flight-study")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="JSON lines, one flight each, appended as flights finish; flights already there are skipped",
    )
    ap.add_argument("--report", action="store_true", help="print the tables of --out, flying nothing")
    args = ap.parse_args(argv)  # fmt: skip
    if args.report and args.out is None:
        ap.error("--report needs --out, the file of flights to report")
    suites = list(SUITES) if args.suite == "both" else [args.suite]
    wanted = TRAINED in args.detectors and not args.report
    model = study_model(args.model, args.width, args.height, args.export_dir) if wanted else None
    records = [r for r in load_records(args.out) if r.get("width") == args.width and r.get("height") == args.height]
    # A record of a course drawn otherwise than the suite draws that seed today (its family or config
    # changed since it was flown) is stale: it is flown again, and left out of the tables.
    courses: dict[tuple[str, int], tuple[str, str]] = {}
    for r in records:
        key = (r["suite"], int(r["seed"]))
        if key not in courses:
            course = make_course(key[1], suite=key[0])
            courses[key] = (course.family, course_digest(course))

    def current(r: dict) -> bool:  # a record without a fingerprint cannot show it is of today's course
        family, digest = courses[(r["suite"], int(r["seed"]))]
        return r.get("family") == family and r.get("course") == digest

    stale = [r for r in records if not current(r)]
    if stale:
        print(f"{len(stale)} flights in {args.out} are of courses the suite no longer draws: flown again", flush=True)
        records = [r for r in records if current(r)]
    done = {_key(r) for r in records}
    courses_flown = range(0 if args.report else args.courses)
    # Seed-major order: a cut-off run has every setting on its first seeds.
    tasks = [
        (suite, depth, det, mode, seed, args.width, args.height, model)
        for suite in suites
        for seed in courses_flown
        for depth in args.depths
        for mode in args.modes
        for det in args.detectors
        if (suite, depth, det, mode, seed, args.width, args.height) not in done
    ]
    print(f"{len(tasks)} flights to fly ({len(done)} already in {args.out})", flush=True)
    t0 = time.perf_counter()
    sink = args.out.open("a", encoding="utf-8") if args.out is not None else None
    try:
        for record in _run_tasks(tasks, args.jobs):
            records.append(record)
            if sink is not None:
                sink.write(json.dumps(record, default=float) + "\n")
                sink.flush()
            print(f"{record['suite']} {record['depth']} {record['mode']} {record['detector']} seed {record['seed']}: "
                  f"{record['outcome']} ({record['wall_s']:.0f} s)", flush=True)  # fmt: skip
    finally:
        if sink is not None:
            sink.close()
    for suite in suites:
        for depth in STUDY_DEPTHS:
            flown = [r for r in records if r["suite"] == suite and _depth(r) == depth]
            if not flown:
                continue
            n = len({r["seed"] for r in flown})
            print(f"\n### The detector study, {suite} suite, {depth} depth, {args.width} x {args.height} frames, "
                  f"{n} course seeds\n")  # fmt: skip
            print(study_header(depth))
            print("\n".join(study_rows(records, suite, depth)))
            print("\n" + "\n".join(study_gaps(records, suite, depth)))
    print(f"\nwall time {time.perf_counter() - t0:.0f} s ({args.jobs} process{'es' if args.jobs > 1 else ''})")


def _worker_init() -> None:
    import cv2

    cv2.setNumThreads(1)


def _run_tasks(tasks: list, jobs: int):
    if jobs <= 1:
        _worker_init()
        for task in tasks:
            yield fly_study(task)
        return
    with ProcessPoolExecutor(jobs, initializer=_worker_init) as pool:
        for future in as_completed([pool.submit(fly_study, t) for t in tasks]):
            yield future.result()


if __name__ == "__main__":
    main()
