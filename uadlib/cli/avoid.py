"""uad-avoid: paper 000's visual obstacle avoidance on stereo frames, one flight command per frame.

    uad-avoid LEFT RIGHT --model X.onnx --calib C.yaml     two images, two videos or two folders
    uad-avoid --sim --model X.onnx [--seed 0]              a closed-loop flight through a simulated course

Each frame is rectified, ranged by SGBM, detected by the exported model (onnxruntime, no torch),
ranged per obstacle by Algorithm 2 and decided by Algorithm 1. One JSON command per frame goes to
stdout; runs/avoid/NAME gets commands.jsonl, the overlays (or a video) and summary.json. With
``--sim`` the commands fly the simulated drone, and the summary adds collisions, path completion and
clearance; ``--truth`` flies it with the ground-truth detector stand-in instead of a model (the flight
is the library's :func:`uadlib.sim.flight.run.fly_course`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from uadlib.cli.args import (
    OneLineParser,
    add_run_folder_arguments,
    finish_frames_run,
    make_run_folder,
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
    ap.add_argument("left", nargs="?", help="left image, video or folder of images")
    ap.add_argument("right", nargs="?", help="right image, video or folder of images")
    ap.add_argument("--model", help="ONNX detector exported by uad-export")
    ap.add_argument("--calib", help="stereo calibration file (YAML/JSON written by uadlib.stereo.save_calibration)")
    ap.add_argument("--sim", action="store_true", help="fly a simulated course in closed loop instead of reading files")
    ap.add_argument("--truth", action="store_true", help="--sim: ground-truth detections instead of --model")
    ap.add_argument("--seed", type=non_negative_int, default=0, help="--sim: course seed (default 0)")
    ap.add_argument("--save-frames", action="store_true", help="--sim: also write the rendered pairs and calib.yaml")
    ap.add_argument("--max-steps", type=positive_int, default=None, help="--sim: end the flight after this many frames")
    ap.add_argument("--conf", type=unit_interval, default=0.25, help="detection confidence threshold (default 0.25)")
    ap.add_argument("--iou", type=unit_interval, default=0.7, help="NMS IoU threshold (default 0.7)")
    ap.add_argument("--threads", type=positive_int, default=None, help="onnxruntime intra-op threads")
    ap.add_argument(
        "--kind",
        type=_kind,
        action="append",
        default=[],
        metavar="CLASS=KIND",
        help="map a class name to an obstacle kind of Algorithm 2 (pole, tree, person, car); repeatable",
    )
    ap.add_argument("--video", action="store_true", help="write overlay.mp4 instead of one overlay image per frame")
    ap.add_argument("--no-draw", action="store_true", help="write no overlays")
    add_run_folder_arguments(ap, "runs/avoid")
    ap.add_argument("--quiet", action="store_true", help="no per-frame JSON on stdout, no progress bar")
    return ap


def _config(args):
    from uadlib.avoid import AvoidanceConfig

    config = AvoidanceConfig()
    if args.kind:
        config = dataclasses.replace(config, class_kinds={**config.class_kinds, **dict(args.kind)})
    return config


def _detector(args):
    from uadlib.runtime import Detector

    return Detector(args.model, conf=args.conf, iou=args.iou, threads=args.threads)


def _emit(record: dict, quiet: bool) -> None:
    if not quiet:
        print(json.dumps({"frame": record["frame"], **record["command"]}), flush=True)


def _load_files(args):
    """The stereo pairs and the pipeline for LEFT RIGHT; a bad input fails here, before a run folder is made."""
    from uadlib.avoid.pipeline import AvoidancePipeline
    from uadlib.avoid.sources import stereo_pairs
    from uadlib.stereo import load_calibration

    pairs = stereo_pairs(args.left, args.right)  # a bad input fails before the model loads
    calibration = load_calibration(args.calib)
    return pairs, AvoidancePipeline(_detector(args), calibration, _config(args))


def _run_files(args, pairs, pipeline, save_dir: Path) -> dict:
    from tqdm import tqdm

    from uadlib.avoid.record import AvoidRecorder
    from uadlib.avoid.sources import count_pairs

    total = count_pairs(args.left, args.right)
    recorder = AvoidRecorder(save_dir, draw=not args.no_draw, video=args.video)
    start = time.perf_counter()
    try:
        for pair in tqdm(pairs, total=total, desc=PROG, unit="frame", disable=args.quiet, file=sys.stderr):
            if pair.left is None or pair.right is None:
                recorder.skip(pair.name, pair.problem)
                tqdm.write(f"{PROG}: warning: skipped {pair.name}: {pair.problem}", file=sys.stderr)
                continue
            if pair.fps:
                recorder.fps = pair.fps
            _emit(recorder.write(pair.name, pipeline(pair.left, pair.right)), args.quiet)
    finally:
        summary = recorder.close(seconds=round(time.perf_counter() - start, 2), model=str(args.model))
    return summary


def _fly(args, save_dir: Path, detector) -> dict:
    """``--sim``: :func:`uadlib.sim.flight.run.fly_course` with the parsed options; returns the run's summary."""
    from uadlib.sim.flight.run import fly_course

    flight = fly_course(
        None if args.truth else args.model,
        save_dir,
        args.seed,
        detector=detector,
        config=_config(args),
        max_steps=args.max_steps,
        draw=not args.no_draw,
        video=args.video,
        save_frames=args.save_frames,
        on_frame=lambda record: _emit(record, args.quiet),
    )
    return flight.summary


def _check(args, ap: argparse.ArgumentParser) -> None:
    if args.sim:
        if args.left or args.right or args.calib:
            ap.error("--sim renders its own stereo frames: give no LEFT/RIGHT and no --calib")
        if not args.truth and not args.model:
            ap.error("--sim needs --model X.onnx (or --truth for the ground-truth detector)")
        if args.truth and args.model:
            ap.error("give --model or --truth, not both")
        return
    for flag, given in (("--truth", args.truth), ("--save-frames", args.save_frames), ("--max-steps", args.max_steps)):
        if given:
            ap.error(f"{flag} applies to --sim only")
    if not (args.left and args.right):
        ap.error("give LEFT and RIGHT (two images, two videos or two folders), or --sim")
    if not args.model or not args.calib:
        ap.error("files need --model X.onnx and --calib C.yaml")


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    _check(args, ap)
    from uadlib.runtime import RuntimeInputError
    from uadlib.stereo import CalibrationFileError

    try:
        if args.sim:
            detector = None if args.truth else _detector(args)  # a bad model fails before a run folder is made
            save_dir, created = make_run_folder(args)
            summary = _fly(args, save_dir, detector)
        else:
            pairs, pipeline = _load_files(args)
            save_dir, created = make_run_folder(args)
            summary = _run_files(args, pairs, pipeline, save_dir)
    except (RuntimeInputError, CalibrationFileError, FileNotFoundError) as e:
        print(f"{PROG}: {one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    source = "the simulated flight" if args.sim else f"{args.left} / {args.right}"
    return finish_frames_run(PROG, summary, format_summary(summary), save_dir, created, source)


def format_summary(summary: dict) -> str:
    """The end-of-run report, a few lines."""
    ms = summary["mean_ms"]
    actions = ", ".join(f"{k} {v}" for k, v in sorted(summary["actions"].items())) or "none"
    lines = [
        f"{summary['frames']} frames ({len(summary['skipped'])} skipped); commands: {actions}",
        "per frame: "
        + ", ".join(f"{k} {ms[k]:.1f} ms" for k in ("rectify", "sgbm", "detect", "plan"))
        + f" = {ms['total']:.1f} ms ({summary['pipeline_fps'] or 0:.1f} frames/s)",
    ]
    for line in summary.get("report", []):
        lines.append(line)
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
