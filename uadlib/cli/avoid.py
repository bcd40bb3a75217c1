"""uad-avoid: paper 000's visual obstacle avoidance on stereo frames, one flight command per frame.

    uad-avoid LEFT RIGHT --model X.onnx --calib C.yaml     two images, two videos or two folders
    uad-avoid SRC [SRC2] --model X.onnx --calib C.yaml     a live side-by-side stream, or two live sources
    uad-avoid --sim --model X.onnx [--seed 0] [--suite hard]  a closed-loop flight through a simulated course
    uad-avoid --config avoid.yaml [--print-config]         every setting of the run from one file

Each frame is rectified, ranged by SGBM, detected by the exported model (onnxruntime, no torch),
ranged per obstacle by Algorithm 2 and decided by Algorithm 1. One JSON command per frame goes to
stdout; runs/avoid/NAME gets commands.jsonl, the overlays (or a video), summary.json and config.yaml
(the effective settings). With ``--sim`` the commands fly the simulated drone, and the summary adds
collisions, path completion and clearance; ``--truth`` flies it with the ground-truth detector
stand-in instead of a model (the flight is the library's :func:`uadlib.sim.flight.run.fly_course`).
``--mavlink CONNECTION`` also sends every command to an autopilot (uadlib.vehicle.MavlinkVehicle).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from uadlib.avoid.run import is_live
from uadlib.cli.args import (
    OneLineParser,
    add_backend_arguments,
    add_run_folder_arguments,
    add_verbosity_arguments,
    apply_verbosity,
    finish_frames_run,
    guarded,
    non_negative_int,
    one_line,
    positive_int,
    unit_interval,
)

PROG = "uad-avoid"


def _kind(text: str) -> tuple[str, str]:
    name, sep, kind = text.partition("=")
    if not sep or not name or not kind:
        raise argparse.ArgumentTypeError(f"expected CLASS=KIND such as obstacle=pole, got {text!r}")
    return name, kind


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument("left", nargs="?", help="left image, video or folder; or a live source (side-by-side alone)")
    ap.add_argument("right", nargs="?", help="right image, video or folder; or a second live source")
    ap.add_argument("--config", help="settings file (YAML: camera, detector, planner, sgbm, vehicle; docs/avoid.md)")
    ap.add_argument("--print-config", action="store_true", help="write the effective settings (YAML) and exit")
    ap.add_argument("--model", help="detector exported by uad-export (.onnx, or OpenVINO .xml)")
    add_backend_arguments(ap)
    ap.set_defaults(backend=None, precision=None)  # unset: the --config file's (default auto)
    ap.add_argument("--calib", help="stereo calibration file (YAML/JSON written by uadlib.stereo.save_calibration)")
    ap.add_argument("--sim", action="store_true", help="fly a simulated course in closed loop instead of reading files")
    ap.add_argument("--truth", action="store_true", help="--sim: ground-truth detections instead of --model")
    ap.add_argument("--seed", type=non_negative_int, default=0, help="--sim: course seed (default 0)")
    ap.add_argument(
        "--suite",
        choices=("standard", "hard"),
        default="standard",
        help="--sim: the course suite (hard: where perception decides; docs/flight.md)",
    )
    ap.add_argument("--save-frames", action="store_true", help="--sim: also write the rendered pairs and calib.yaml")
    ap.add_argument("--max-steps", type=positive_int, default=None, help="--sim: end the flight after this many frames")
    ap.add_argument("--max-frames", type=positive_int, default=None, help="stop after this many frames")
    ap.add_argument("--mode", choices=("robust", "paper"), default=None, help="Algorithm 1's mode (default robust)")
    ap.add_argument("--conf", type=unit_interval, default=None, help="detection confidence threshold (default 0.25)")
    ap.add_argument("--iou", type=unit_interval, default=None, help="NMS IoU threshold (default 0.7)")
    ap.add_argument("--threads", type=positive_int, default=None, help="onnxruntime intra-op threads")
    ap.add_argument(
        "--kind",
        type=_kind,
        action="append",
        default=[],
        metavar="CLASS=KIND",
        help="map a class name to an obstacle kind of Algorithm 2 (pole, tree, person, car); repeatable",
    )
    ap.add_argument("--mavlink", metavar="CONNECTION", help="send each command to an autopilot (udpout:HOST:PORT ...)")
    ap.add_argument("--video", action="store_true", help="write overlay.mp4 instead of one overlay image per frame")
    ap.add_argument("--no-draw", action="store_true", help="write no overlays")
    add_run_folder_arguments(ap, "runs/avoid")
    add_verbosity_arguments(ap, quiet="no per-frame JSON on stdout, no progress bar")
    return ap


def _settings(args, ap: argparse.ArgumentParser | None = None):
    """The settings file (or the defaults) with the command line's values on top; a ``--kind`` that names
    no obstacle kind of the settings is a command-line error (``ap``)."""
    from uadlib.avoid.settings import load_avoid_settings
    from uadlib.core.settings import replace_section

    settings = load_avoid_settings(args.config)
    known = settings.planner.kinds.names
    unknown = [(name, kind) for name, kind in args.kind if kind not in known]
    if unknown and ap is not None:  # told by the parser, in its one-line form, before anything is loaded
        name, kind = unknown[0]
        ap.error(f"argument --kind: {name}={kind}: {kind!r} is not an obstacle kind ({', '.join(known)})")
    settings = replace_section(settings, "camera", left=args.left, right=args.right, calib=args.calib)
    settings = replace_section(settings, "detector", model=args.model, conf=args.conf, iou=args.iou)
    settings = replace_section(settings, "detector", threads=args.threads)
    settings = replace_section(settings, "detector", backend=args.backend, precision=args.precision)
    kinds = {**settings.planner.class_kinds, **dict(args.kind)} if args.kind else None
    settings = replace_section(settings, "planner", mode=args.mode, class_kinds=kinds)
    return replace_section(settings, "vehicle", mavlink=args.mavlink)


def _warn(message: str) -> None:
    from tqdm import tqdm

    tqdm.write(f"{PROG}: warning: {message}", file=sys.stderr)


def _emit(record: dict, quiet: bool) -> None:
    if not quiet:
        print(json.dumps({"frame": record["frame"], **record["command"]}), flush=True)


def _fly(args, settings, save_dir: Path, detector) -> dict:
    """``--sim``: :func:`uadlib.sim.flight.run.fly_course` with the parsed options; returns the run's summary."""
    from uadlib.sim.flight.run import fly_course

    flight = fly_course(
        None if args.truth else settings.detector.model,
        save_dir,
        args.seed,
        suite=args.suite,
        detector=detector,
        config=settings.planner,
        sgbm=settings.sgbm,
        max_steps=args.max_steps,
        draw=not args.no_draw,
        video=args.video,
        save_frames=args.save_frames,
        on_frame=lambda record: _emit(record, args.quiet),
    )
    return flight.summary


def _check(args, settings, ap: argparse.ArgumentParser) -> None:
    camera, model = settings.camera, settings.detector.model
    if args.sim:
        if args.left or args.right or args.calib:
            ap.error("--sim renders its own stereo frames: give no LEFT/RIGHT and no --calib")
        if not args.truth and not model:
            ap.error("--sim needs --model X.onnx (or --truth for the ground-truth detector)")
        if args.truth and args.model:
            ap.error("give --model or --truth, not both")
        if settings.vehicle.mavlink:
            ap.error("--sim flies the simulated drone: give no --mavlink (nor vehicle.mavlink)")
        if args.max_frames:
            ap.error("--sim ends its flight with --max-steps, not --max-frames")
        return
    for flag, given in (("--truth", args.truth), ("--save-frames", args.save_frames), ("--max-steps", args.max_steps)):
        if given:
            ap.error(f"{flag} applies to --sim only")
    if not (camera.left and (camera.right or is_live(settings))):
        ap.error("give LEFT and RIGHT (two images, two videos, two folders or two live sources), a side-by-side "
                 "live source, or --sim")  # fmt: skip
    if not model or not camera.calib:
        ap.error("stereo frames need --model X.onnx and --calib C.yaml")


def _open_vehicle(settings):
    """The MAVLink link when one is asked for (waits for the vehicle's heartbeat, bounded), else None."""
    vehicle_settings = settings.vehicle
    if not vehicle_settings.mavlink:
        return None
    vehicle = vehicle_settings.open(on_event=_warn)
    if vehicle_settings.link_wait_s and not vehicle.wait_link(timeout=vehicle_settings.link_wait_s):
        _warn(f"no vehicle heartbeat on {vehicle_settings.mavlink} yet; setpoints start when it comes")
    return vehicle


def _keep_settings(settings, save_dir: Path) -> None:
    from uadlib.core.files import atomic_write
    from uadlib.core.settings import dump_settings

    with atomic_write(save_dir / "config.yaml", "w", encoding="utf-8", fsync=False) as f:
        f.write(dump_settings(settings))


def check_kind_classes(kinds: list[tuple[str, str]], detector, model: str | None) -> None:
    """Every class name of ``--kind CLASS=KIND`` must be one of the model's classes (case-insensitive, as
    the planner matches them); raises ``RuntimeInputError`` naming the model's classes otherwise."""
    from uadlib.runtime import RuntimeInputError

    names = [str(n) for n in getattr(detector, "names", None) or []]
    known = {n.strip().lower() for n in names}
    for name, kind in kinds:
        if name.strip().lower() not in known:
            raise RuntimeInputError(
                f"--kind {name}={kind}: the model {model} has no class {name!r} (its classes: {', '.join(names)})"
            )


def _run(args, settings) -> int:
    """Open the input and the model (a bad one fails before the run folder is made), then run into the
    run folder, which this run owns (its lock) until it ends and which goes again when the run fails."""
    from uadlib.avoid.run import make_detector, open_stereo_run

    camera = settings.camera
    if args.sim:
        detector = None if args.truth else make_detector(settings)
        if detector is not None:
            check_kind_classes(args.kind, detector, settings.detector.model)
        fly = lambda save_dir: _fly(args, settings, save_dir, detector)  # noqa: E731
        return _in_run_folder(args, settings, fly, "the simulated flight")
    run = open_stereo_run(settings, warn=_warn)
    vehicle = None
    try:
        check_kind_classes(args.kind, run.pipeline.detector, settings.detector.model)
        vehicle = _open_vehicle(settings)
        return _in_run_folder(
            args,
            settings,
            lambda save_dir: _stereo(args, settings, run, save_dir, vehicle),
            f"{camera.left} / {camera.right or '(side by side)'}",
        )
    finally:
        run.close()
        if vehicle is not None:
            vehicle.close()


def _stereo(args, settings, run, save_dir: Path, vehicle) -> dict:
    from uadlib.avoid.run import run_stereo

    return run_stereo(
        run,
        save_dir,
        model=settings.detector.model,
        draw=not args.no_draw,
        video=args.video,
        max_frames=args.max_frames,
        vehicle=vehicle,
        on_record=lambda record: _emit(record, args.quiet),
        progress=None if args.quiet else PROG,
        warn=_warn,
    )


def _in_run_folder(args, settings, body, source: str) -> int:
    """``body(save_dir)`` (the run: its summary) in the locked run folder; the report and exit status."""
    from uadlib.core.files import RunFolder
    from uadlib.runtime.writers import named_errors

    with RunFolder(args.project, args.name, exist_ok=args.exist_ok) as folder, named_errors(folder.path):
        _keep_settings(settings, folder.path)
        summary = body(folder.path)
    # reported once the run folder is released: a closed stdout (``| head``) cannot take a finished
    # run's records with it
    return finish_frames_run(PROG, summary, format_summary(summary), folder.path, folder.created, source)


@guarded(PROG, "the records written so far are closed")
def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    apply_verbosity(args)
    from uadlib.core.settings import SettingsError, dump_settings

    try:
        settings = _settings(args, ap)
    except SettingsError as e:
        print(f"{PROG}: {one_line(e)}", file=sys.stderr)
        return 2
    if args.print_config:
        print(dump_settings(settings), end="")
        return 0
    _check(args, settings, ap)
    from uadlib.core.files import check_output_folder, check_run_name
    from uadlib.runtime import RuntimeInputError
    from uadlib.stereo import CalibrationFileError
    from uadlib.vehicle import MavlinkUnavailable

    check_run_name(args.name)
    check_output_folder(args.project, "--project")  # before any work: a run cannot fail at its first write
    try:
        return _run(args, settings)
    except (RuntimeInputError, CalibrationFileError, FileNotFoundError, MavlinkUnavailable) as e:
        print(f"{PROG}: {one_line(e)}", file=sys.stderr)
        return 2


def format_summary(summary: dict) -> str:
    """The end-of-run report, a few lines."""
    ms = summary["mean_ms"]
    actions = ", ".join(f"{k} {v}" for k, v in sorted(summary["actions"].items())) or "none"
    lines = [
        f"{summary['frames']} frames ({len(summary['skipped'])} skipped); commands: {actions}",
        "per frame: "
        + ", ".join(f"{k} {ms[k]:.1f} ms" for k in ("rectify", "sgbm", "detect", "plan"))
        + f" = {ms.get('frame', ms['total']):.1f} ms ({summary['pipeline_fps'] or 0:.1f} frames/s)",
    ]
    for line in summary.get("report", []):
        lines.append(line)
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
