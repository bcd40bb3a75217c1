"""uad-track: paper 001's drone pursuit tracking on a video or an image folder, one command per frame.

    uad-track --model DET.onnx --video V.mp4 [--method sap|full]       detector-based tracking
    uad-track --model NET.onnx --video FOLDER --method adnet [--detector DET.onnx | --init-box ...]

``sap`` is the search-area-proposal tracker (particle filter, crop, detect, project back), ``full``
the same detector on whole frames, ``adnet`` the action-decision tracker (``--model`` is then the
action network from uad-track-train; the first box comes from ``--init-box`` or ``--detector``).
Every frame's box goes through the visual servo (Eqs. 4-7) for the high-level command a follower
would fly. runs/track/NAME gets tracks.csv (boxes and commands), track.mp4 (or frames/*.jpg with
``--frames``) and summary.json. The run itself is :func:`uadlib.track.run.track_video`.
"""

from __future__ import annotations

import argparse
import sys

from uadlib.cli.args import (
    OneLineParser,
    add_run_folder_arguments,
    finish_frames_run,
    one_line,
    positive_int,
    unit_interval,
)
from uadlib.track.run import METHODS, TrackerUnavailable, TrackOptions, track_video

PROG = "uad-track"


def _box(text: str) -> tuple[float, float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not (values[2] > values[0] and values[3] > values[1]):
        raise argparse.ArgumentTypeError(f"expected X1,Y1,X2,Y2 with X2 > X1 and Y2 > Y1, got {text!r}")
    return values[0], values[1], values[2], values[3]


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, help="ONNX detector (sap, full) or action network (adnet)")
    ap.add_argument("--video", required=True, help="a video, an image, a folder of images or a glob pattern")
    ap.add_argument("--method", choices=METHODS, default="sap", help="tracker (default sap)")
    ap.add_argument("--detector", help="adnet: ONNX detector that finds the target in the first frame")
    ap.add_argument("--init-box", type=_box, metavar="X1,Y1,X2,Y2", help="the target in the first frame (pixels)")
    ap.add_argument("--reference-size", type=_positive, help="servo reference size sqrt(w h) px (default: first box)")
    ap.add_argument("--conf", type=unit_interval, default=0.25, help="detection confidence threshold (default 0.25)")
    ap.add_argument("--iou", type=unit_interval, default=0.7, help="NMS IoU threshold (default 0.7)")
    ap.add_argument("--threads", type=positive_int, default=None, help="onnxruntime intra-op threads")
    ap.add_argument("--margin", type=_positive, default=4.0, help="sap: crop side / box side (default 4)")
    ap.add_argument("--min-crop", type=_positive, default=160.0, help="sap: smallest crop side px (default 160)")
    ap.add_argument("--lost-after", type=positive_int, default=5, help="sap: misses before the track is lost")
    ap.add_argument("--frames", action="store_true", help="write annotated frames/*.jpg instead of track.mp4")
    ap.add_argument("--no-draw", action="store_true", help="write no annotated frames")
    add_run_folder_arguments(ap, "runs/track")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def _check(args, ap: argparse.ArgumentParser) -> None:
    if args.detector and args.method != "adnet":
        ap.error("--detector applies to --method adnet only (sap and full use --model)")
    if args.method == "adnet" and not (args.detector or args.init_box):
        ap.error("--method adnet needs --init-box X1,Y1,X2,Y2 or --detector DET.onnx for the first box")


def _options(args) -> TrackOptions:
    return TrackOptions(
        model=args.model,
        method=args.method,
        detector=args.detector,
        init_box=args.init_box,
        reference_size=args.reference_size,
        conf=args.conf,
        iou=args.iou,
        threads=args.threads,
        margin=args.margin,
        min_crop=args.min_crop,
        lost_after=args.lost_after,
        video=not args.frames,
        draw=not args.no_draw,
    )


def _warn(message: str) -> None:
    from tqdm import tqdm

    tqdm.write(f"{PROG}: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    _check(args, ap)
    from uadlib.runtime import RuntimeInputError

    try:
        run = track_video(
            args.video,
            _options(args),
            project=args.project,
            name=args.name,
            exist_ok=args.exist_ok,
            progress=None if args.quiet else PROG,
            warn=_warn,
        )
    except TrackerUnavailable as e:
        print(f"{PROG}: --method adnet: {one_line(e)}", file=sys.stderr)
        return 2
    except (RuntimeInputError, FileNotFoundError) as e:
        print(f"{PROG}: {one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    return finish_frames_run(PROG, run.summary, format_summary(run.summary), run.save_dir, run.created, args.video)


def format_summary(summary: dict) -> str:
    """The end-of-run report, two lines."""
    actions = ", ".join(f"{k} {v}" for k, v in sorted(summary["actions"].items())) or "none"
    fps = summary["fps"] or 0
    counts = f"{summary['frames']} frames ({len(summary['skipped'])} skipped, {summary['lost']} lost)"
    speed = f"{summary['method']}: {summary['mean_ms']:.1f} ms per frame ({fps:.1f} frames/s)"
    return f"{counts}; commands: {actions}\n{speed}"


if __name__ == "__main__":
    sys.exit(main())
