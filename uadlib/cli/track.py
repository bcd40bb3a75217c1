"""uad-track: paper 001's drone pursuit tracking on a video or an image folder, one command per frame.

    uad-track --model DET.onnx --video V.mp4 [--method sap|full]       detector-based tracking
    uad-track --model NET.onnx --video FOLDER --method adnet [--detector DET.onnx | --init-box ...]
    uad-track --model DET.onnx --video rtsp://HOST/cam --mavlink udpout:HOST:PORT   live, to an autopilot
    uad-track --config track.yaml [--print-config]         every setting of the run from one file

``sap`` is the search-area-proposal tracker (particle filter, crop, detect, project back), ``full``
the same detector on whole frames, ``adnet`` the action-decision tracker (``--model`` is then the
action network from uad-track-train; the first box comes from ``--init-box`` or ``--detector``).
Every frame's box goes through the visual servo (Eqs. 4-7) for the high-level command a follower
would fly (``--mavlink``: sent to an autopilot). runs/track/NAME gets tracks.csv (boxes and commands),
track.mp4 (or frames/*.jpg with ``--frames``), summary.json and config.yaml (the effective settings).
The run itself is :func:`uadlib.track.run.track_video`.
"""

from __future__ import annotations

import argparse
import sys

from uadlib.cli.args import (
    OneLineParser,
    add_backend_arguments,
    add_run_folder_arguments,
    add_verbosity_arguments,
    apply_verbosity,
    finish_frames_run,
    guarded,
    one_line,
    positive_int,
    unit_interval,
)
from uadlib.track.run import METHODS, TrackerUnavailable, track_video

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
    ap.add_argument("--config", help="settings file (YAML: input, tracker, sap, servo, vehicle; docs/tracking.md)")
    ap.add_argument("--print-config", action="store_true", help="write the effective settings (YAML) and exit")
    ap.add_argument("--model", help="ONNX detector (sap, full) or action network (adnet)")
    ap.add_argument("--video", help="a video, an image, a folder of images, a glob pattern or a live source")
    ap.add_argument("--method", choices=METHODS, default=None, help="tracker (default sap)")
    ap.add_argument("--detector", help="adnet: ONNX detector that finds the target in the first frame")
    ap.add_argument("--init-box", type=_box, metavar="X1,Y1,X2,Y2", help="the target in the first frame (pixels)")
    ap.add_argument("--reference-size", type=_positive, help="servo reference size sqrt(w h) px (default: first box)")
    ap.add_argument("--conf", type=unit_interval, default=None, help="detection confidence threshold (default 0.25)")
    ap.add_argument("--iou", type=unit_interval, default=None, help="NMS IoU threshold (default 0.7)")
    ap.add_argument("--threads", type=positive_int, default=None, help="onnxruntime intra-op threads")
    add_backend_arguments(ap)
    ap.set_defaults(backend=None, precision=None)  # unset: the --config file's (default auto)
    ap.add_argument(
        "--control",
        choices=("servo", "actions"),
        default=None,
        help="adnet: steer by the visual servo on its box (default) or by its actions (paper 001, Sec. 2.3)",
    )
    ap.add_argument("--margin", type=_positive, default=None, help="sap: crop side / box side (default 4)")
    ap.add_argument("--min-crop", type=_positive, default=None, help="sap: smallest crop side px (default 160)")
    ap.add_argument("--lost-after", type=positive_int, default=None, help="sap: misses before the track is lost")
    ap.add_argument("--max-frames", type=positive_int, default=None, help="stop after this many frames")
    ap.add_argument("--mavlink", metavar="CONNECTION", help="send each servo command to an autopilot")
    ap.add_argument("--frames", action="store_true", help="write annotated frames/*.jpg instead of track.mp4")
    ap.add_argument("--no-draw", action="store_true", help="write no annotated frames")
    add_run_folder_arguments(ap, "runs/track")
    add_verbosity_arguments(ap, quiet="no progress bar")
    return ap


def _settings(args):
    """The settings file (or the defaults) with the command line's values on top."""
    from uadlib.core.settings import replace_section
    from uadlib.track.settings import load_track_settings

    s = load_track_settings(args.config)
    s = replace_section(s, "input", video=args.video, max_frames=args.max_frames)
    s = replace_section(s, "tracker", method=args.method, model=args.model, detector=args.detector)
    s = replace_section(s, "tracker", init_box=args.init_box, reference_size=args.reference_size)
    s = replace_section(s, "tracker", conf=args.conf, iou=args.iou, threads=args.threads)
    s = replace_section(s, "tracker", backend=args.backend, precision=args.precision)
    s = replace_section(s, "servo", control=args.control)
    s = replace_section(s, "sap", margin=args.margin, min_crop=args.min_crop, lost_after=args.lost_after)
    if args.conf is not None:  # the detector's threshold is also the tracker's
        s = replace_section(s, "sap", conf=args.conf, redetect_conf=max(s.sap.redetect_conf, args.conf))
    return replace_section(s, "vehicle", mavlink=args.mavlink)


def _check(settings, ap: argparse.ArgumentParser) -> None:
    t = settings.tracker
    if not t.model or not settings.input.video:
        ap.error("--model and --video are required (or tracker.model and input.video in --config)")
    if settings.servo.control == "actions" and t.method != "adnet":
        ap.error(f"--control actions steers by the action network's moves: it needs --method adnet, not {t.method}")
    if t.detector and t.method != "adnet":
        ap.error("--detector applies to --method adnet only (sap and full use --model)")
    if t.method == "adnet" and not (t.detector or t.init_box):
        ap.error("--method adnet needs --init-box X1,Y1,X2,Y2 or --detector DET.onnx for the first box")


def _warn(message: str) -> None:
    from tqdm import tqdm

    tqdm.write(f"{PROG}: warning: {message}", file=sys.stderr)


def _run(args, settings):
    from uadlib.core.settings import dump_settings
    from uadlib.track.settings import track_options

    vehicle = None
    if settings.vehicle.mavlink:
        vehicle = settings.vehicle.open(on_event=_warn)
        wait = settings.vehicle.link_wait_s
        if wait and not vehicle.wait_link(timeout=wait):
            _warn(f"no vehicle heartbeat on {settings.vehicle.mavlink} yet; setpoints start when it comes")
    try:
        return track_video(
            settings.input.video,
            track_options(settings, video=not args.frames, draw=not args.no_draw),
            project=args.project,
            name=args.name,
            exist_ok=args.exist_ok,
            progress=None if args.quiet else PROG,
            warn=_warn,
            vehicle=vehicle,
            config_yaml=dump_settings(settings),
        )
    finally:
        if vehicle is not None:
            vehicle.close()


@guarded(PROG, "the records written so far are closed")
def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    apply_verbosity(args)
    from uadlib.core.settings import SettingsError, dump_settings

    try:
        settings = _settings(args)
    except SettingsError as e:
        print(f"{PROG}: {one_line(e)}", file=sys.stderr)
        return 2
    if args.print_config:
        print(dump_settings(settings), end="")
        return 0
    _check(settings, ap)
    from uadlib.core.files import check_output_folder, check_run_name
    from uadlib.runtime import RuntimeInputError
    from uadlib.vehicle import MavlinkUnavailable

    check_run_name(args.name)
    check_output_folder(args.project, "--project")  # before the vehicle link is opened
    try:
        run = _run(args, settings)
    except TrackerUnavailable as e:
        print(f"{PROG}: --method adnet: {one_line(e)}", file=sys.stderr)
        return 2
    except (RuntimeInputError, FileNotFoundError, MavlinkUnavailable) as e:
        print(f"{PROG}: {one_line(e)}", file=sys.stderr)
        return 2
    source = settings.input.video
    return finish_frames_run(PROG, run.summary, format_summary(run.summary), run.save_dir, run.created, source)


def format_summary(summary: dict) -> str:
    """The end-of-run report, two lines."""
    actions = ", ".join(f"{k} {v}" for k, v in sorted(summary["actions"].items())) or "none"
    fps = summary["fps"] or 0
    counts = f"{summary['frames']} frames ({len(summary['skipped'])} skipped, {summary['lost']} lost)"
    speed = f"{summary['method']}: {summary['mean_ms']:.1f} ms per frame ({fps:.1f} frames/s)"
    return f"{counts}; commands: {actions}\n{speed}"


if __name__ == "__main__":
    sys.exit(main())
