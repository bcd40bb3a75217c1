"""uad-predict SOURCE --model X.onnx|X.xml|X.pt: detect objects in images, folders, glob patterns or videos.

An ``.onnx`` model (or an OpenVINO IR ``.xml``) runs through onnxruntime or OpenVINO with no torch import
(``uadlib.runtime``; ``--backend``, ``--precision``); a ``.pt`` checkpoint runs through torch
(``uadlib.models.predictor``). Both give the same outputs: drawn
images/videos, YOLO-format labels and optionally predictions.json, in runs/predict/NAME.
"""

from __future__ import annotations

import argparse
import re
import sys
import warnings
from pathlib import Path

from uadlib.cli.args import (
    OneLineParser,
    add_backend_arguments,
    add_run_folder_arguments,
    add_verbosity_arguments,
    apply_verbosity,
    guarded,
    positive_int,
    unit_interval,
)

PROG = "uad-predict"


def _classes(text: str) -> list[int]:
    parts = [p for p in re.split(r"[,\s]+", text) if p]
    if not parts or not all(p.isdigit() for p in parts):
        raise argparse.ArgumentTypeError(f"expected class ids like 0 2 or 0,2, got {text!r}")
    return [int(p) for p in parts]


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument(
        "source",
        help="an image, a folder, a glob pattern ('imgs/*.jpg'), a video, or a live source (camera index, "
        "stream URL, GStreamer pipeline; docs/live.md)",
    )
    ap.add_argument(
        "--model",
        required=True,
        help="ONNX file exported by uadlib (.onnx), its OpenVINO IR (.xml) or a uadlib checkpoint (.pt)",
    )
    ap.add_argument("--conf", type=unit_interval, default=0.25, help="confidence threshold (default 0.25)")
    ap.add_argument("--iou", type=unit_interval, default=0.7, help="NMS IoU threshold (default 0.7)")
    ap.add_argument(
        "--imgsz",
        type=positive_int,
        default=None,
        help=".pt: square input size (default: the training size); .onnx: must equal the exported size",
    )
    ap.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N (default cpu)")
    add_backend_arguments(ap)
    ap.add_argument("--threads", type=positive_int, default=None, help="intra-op threads (default: the runtime's)")
    ap.add_argument("--batch", type=positive_int, default=8, help="images per model call for dynamic-batch models")
    ap.add_argument("--max-frames", type=positive_int, default=None, help="live source: stop after this many frames")
    ap.add_argument("--max-det", type=positive_int, default=300, help="detections kept per image (default 300)")
    ap.add_argument("--classes", type=_classes, nargs="+", default=None, metavar="ID", help="keep only these class ids")
    ap.add_argument("--agnostic", action="store_true", help="class-agnostic NMS")
    ap.add_argument(
        "--save-txt",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="write YOLO-format labels/NAME.txt (default on)",
    )
    ap.add_argument("--save-conf", action="store_true", help="append the confidence to each label line")
    ap.add_argument("--save-json", action="store_true", help="write predictions.json")
    ap.add_argument("--no-draw", action="store_true", help="do not write annotated images and videos")
    add_run_folder_arguments(ap, "runs/predict")
    add_verbosity_arguments(ap, quiet="no progress bar")
    return ap


def _onnx_providers(device: str):
    if device == "cpu":
        return None
    m = re.fullmatch(r"cuda(?::(\d+))?", device)
    if not m:
        from uadlib.runtime import RuntimeInputError

        raise RuntimeInputError(f"--device {device!r}: expected cpu, cuda or cuda:N")
    return [("CUDAExecutionProvider", {"device_id": int(m.group(1) or 0)}), "CPUExecutionProvider"]


def build_detector(args):
    """The detector ``args.model`` names: onnxruntime for .onnx, torch for .pt."""
    from uadlib.runtime import RuntimeInputError

    model = Path(args.model)
    classes = None if args.classes is None else [c for group in args.classes for c in group]
    common = dict(
        conf=args.conf,
        iou=args.iou,
        threads=args.threads,
        imgsz=args.imgsz,
        classes=classes,
        agnostic=args.agnostic,
        max_det=args.max_det,
        batch=args.batch,
    )
    exported = model.suffix.lower() in (".onnx", ".xml")
    if not exported and (args.backend, args.precision) != ("auto", "auto"):
        raise RuntimeInputError(f"--backend/--precision apply to an exported model (.onnx, .xml), not {model.name}")
    if exported:
        from uadlib.runtime import Detector

        providers = _onnx_providers(args.device)
        return Detector(model, providers=providers, backend=args.backend, precision=args.precision, **common)
    if model.suffix.lower() == ".pt":
        if not model.is_file():
            raise RuntimeInputError(f"{model}: no such model file")
        from uadlib.models.predictor import TorchDetector

        return TorchDetector(model, device=args.device, **common)
    raise RuntimeInputError(f"--model {model}: expected a .onnx file or a .pt checkpoint (or an OpenVINO IR .xml)")


@guarded(PROG, "the records written so far are closed")
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    apply_verbosity(args)
    from uadlib.core.files import check_output_folder, check_run_name
    from uadlib.runtime import RuntimeInputError

    check_run_name(args.name)
    check_output_folder(args.project, "--project")  # before any work: a run cannot fail at its first write
    live = None
    try:
        live = _open_live(args.source, warn)  # a live source must deliver a first frame
        return _run(args, live)
    except RuntimeInputError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    finally:
        if live is not None:
            live.close()


def warn(message: str) -> None:
    from tqdm import tqdm

    tqdm.write(f"{PROG}: warning: {message}", file=sys.stderr)


def _run(args, live) -> int:
    """Check the source, load the model, then predict into the run folder, which this run owns (its lock)
    until it ends and which is taken away again when the run fails or predicts nothing."""
    from uadlib.core.files import RunFolder
    from uadlib.runtime.predict import predict_source
    from uadlib.runtime.sources import resolve_source

    if live is None:
        resolve_source(args.source)  # a bad source fails before the model loads
    with warnings.catch_warnings(record=True) as caught:  # e.g. imgsz rounded up to the stride
        warnings.simplefilter("always")
        detector = build_detector(args)
    for w in caught:
        warn(str(w.message))
    if hasattr(detector, "describe") and not args.quiet:
        print(f"{PROG}: {detector.describe()}", file=sys.stderr)
    with RunFolder(args.project, args.name, exist_ok=args.exist_ok) as run:
        if live is not None:
            return _finish_live(args, detector, live, run, warn)
        summary = predict_source(
            detector,
            args.source,
            run.path,
            save_txt=args.save_txt,
            save_conf=args.save_conf,
            save_json=args.save_json,
            draw=not args.no_draw,
            progress=not args.quiet,
            warn=warn,
        )
        if summary.frames:
            run.keep()  # predictions are on disk: a closed stdout (``| head``) cannot take them with it
        print(summary)
        if summary.frames == 0:
            run.discard()  # nothing was predicted: no run folder left behind
            print(f"{PROG}: none of the {len(summary.skipped)} images could be read", file=sys.stderr)
            return 2
    print(f"Results saved to {run.path}")
    return 0


def _open_live(source: str, warn):
    """A started :class:`uadlib.runtime.live.LiveSource` for a camera, stream or pipeline (None for files)."""
    from uadlib.runtime.live import LiveSource, is_live_source

    if not is_live_source(source):
        return None
    live = LiveSource(source, on_event=warn)
    try:
        live.wait_first(10)
    except BaseException:
        live.close()
        raise
    return live


def _finish_live(args, detector, live, run, warn) -> int:
    """Predict on the live source until it ends, ``--max-frames`` or Ctrl-C (exit 130); records closed."""
    from uadlib.runtime.live import predict_live

    summary, stats = predict_live(
        detector,
        live,
        run.path,
        save_txt=args.save_txt,
        save_conf=args.save_conf,
        save_json=args.save_json,
        draw=not args.no_draw,
        max_frames=args.max_frames,
        warn=warn,
    )
    if summary.frames:
        run.keep()  # predictions are on disk: a closed stdout cannot take them with it
    print(summary)
    print(f"{stats['source']}: {stats['dropped']} frames dropped for newer ones, {stats['reconnects']} reconnects")
    if stats["interrupted"]:
        print(f"Results saved to {run.path}")
        print(f"{PROG}: interrupted; the records written so far are closed", file=sys.stderr)
        return 130
    if summary.frames == 0:
        run.discard()
        print(f"{PROG}: {stats['source']} gave no frame ({stats['gave_up'] or 'ended'})", file=sys.stderr)
        return 2
    print(f"Results saved to {run.path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
