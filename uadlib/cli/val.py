"""uad-val MODEL [--data DATA.yaml] [--single-cls] [--protocol yolo|coco|both]: evaluate a checkpoint or ONNX detector.

A checkpoint written by uad-train is evaluated, by default, on the data it was trained on and with
its single-class setting; --data and --single-cls / --no-single-cls override them. A dataset
whose class count differs from the model's is refused (exit status 2) unless evaluated single-class.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from uadlib.cli.args import (
    OneLineParser,
    add_backend_arguments,
    add_verbosity_arguments,
    apply_verbosity,
    guarded,
    needs_training_packages,
    non_negative_int,
    positive_int,
    unit_interval,
)

if TYPE_CHECKING:
    from uadlib.engine.run_results import ValResults

PROTOCOLS = ("yolo", "coco", "both")  # uadlib.engine.validator.VAL_PROTOCOLS, kept here so --help stays torch-free

EPILOG = """\
defaults: a .pt checkpoint from uad-train is evaluated on its training data (the dataset YAML it
recorded) and as single-class when it was trained with single_cls; an ONNX file or a checkpoint
without that record uses the synthetic UAD set (4 classes). Exit status 2: unreadable model or
data, an empty split, class counts that differ (the message names both), labels of another task
than the model's (5-column boxes for an OBB model, 9-column corners for a detect model), an --imgsz
other than an exported file's fixed size, or an action network instead of a detector. A split with no
labelled object is evaluated with a warning.
"""


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(
        prog="uad-val",
        description=__doc__.splitlines()[0],
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("model", help="uadlib checkpoint (.pt), or a file exported by uadlib (.onnx, OpenVINO .xml)")
    ap.add_argument(
        "--data",
        default=None,
        help="dataset YAML or a name in configs/data/ (default: the checkpoint's training data, "
        "else the synthetic UAD set)",
    )
    ap.add_argument(
        "--single-cls",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="evaluate every class as one (default: as the checkpoint was trained; ONNX: off)",
    )
    ap.add_argument("--split", default="val", choices=("train", "val", "test"))
    ap.add_argument(
        "--imgsz",
        type=image_size,
        default=None,
        help="input size: N, or H,W (also HxW) for a rectangular one (default: the ONNX file's, else the "
        "checkpoint's training imgsz, else 640)",
    )
    ap.add_argument("--batch", type=positive_int, default=16)
    ap.add_argument("--conf", type=unit_interval, default=0.001, help="confidence threshold before NMS")
    ap.add_argument("--iou", type=unit_interval, default=0.7, help="NMS IoU threshold")
    ap.add_argument("--max-det", type=positive_int, default=300)
    ap.add_argument("--workers", type=non_negative_int, default=2)
    ap.add_argument(
        "--threads",
        type=positive_int,
        default=None,
        help="torch intra-op threads (default: automatic, as uad-train: the usable cores less those other "
        "processes keep busy)",
    )
    ap.add_argument("--device", default="cpu")
    add_backend_arguments(ap)
    ap.add_argument("--project", default="runs/val", help="folder of run directories")
    ap.add_argument("--name", default="exp")
    ap.add_argument("--save-json", action="store_true", help="also write COCO-style predictions.json")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument(
        "--protocol",
        default="yolo",
        help="metrics: yolo (the YOLO convention, default), coco (the COCO evaluation tool's twelve "
        "statistics) or both; see docs/metrics.md",
    )
    add_verbosity_arguments(ap)
    return ap


def image_size(text: str) -> int | tuple[int, int]:
    """An argument type: ``N`` (a square input) or ``H,W`` / ``HxW`` (height, width), positive integers."""
    parts = text.lower().replace("x", ",").split(",")
    try:
        sides = [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N or H,W (positive integers), got {text!r}") from None
    if len(sides) not in (1, 2) or min(sides) < 1:
        raise argparse.ArgumentTypeError(f"expected N or H,W (positive integers), got {text!r}")
    return sides[0] if len(sides) == 1 else (sides[0], sides[1])


def _size_at_least(size: int | tuple[int, int] | None, least: int) -> bool:
    return size is None or min(size if isinstance(size, tuple) else (size,)) >= least


def _check_args(args: argparse.Namespace) -> str | None:
    """The first option out of range that its argument type cannot check, as a one-line message (None when all
    are usable)."""
    checks = [
        ("--imgsz", args.imgsz, _size_at_least(args.imgsz, 32), "N or H,W, integers >= 32"),
        ("--protocol", repr(args.protocol), args.protocol in PROTOCOLS, f"one of {', '.join(PROTOCOLS)}"),
    ]
    for flag, value, ok, expected in checks:
        if not ok:
            return f"{flag}: expected {expected}, got {value}"
    return None


@needs_training_packages("uad-val")
@guarded("uad-val", "nothing was written (the results are written at the end)")
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    apply_verbosity(args)
    problem = _check_args(args)
    if problem:
        print(f"uad-val: {problem}", file=sys.stderr)
        return 2
    from uadlib.core.files import check_output_folder, check_run_name

    check_run_name(args.name)  # before any work: an evaluation cannot fail at its first write
    check_output_folder(args.project, "--project")
    # lazy: the torch-backed library loads after parsing (see _load)
    from uadlib.engine.distributed import select_device

    try:
        select_device(args.device)
    except ValueError as e:
        print(f"uad-val: --device: {e}", file=sys.stderr)
        return 2
    try:
        return _run(args)
    except (FileNotFoundError, ValueError, KeyError) as e:  # unusable data found while loading (no usable image ...)
        from uadlib.cli.args import one_line

        print(f"uad-val: {one_line(e)}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    from uadlib.engine.checkpoints import load_error_text
    from uadlib.engine.evaluate import build_loader, empty_set_note, evaluate, resolve_inputs
    from uadlib.engine.validator import ClassCountMismatch

    try:
        inputs = resolve_inputs(
            args.model,
            args.data,
            args.imgsz,
            args.split,
            args.single_cls,
            args.device,
            args.backend,
            args.precision,
            size_flag="--imgsz",
        )
    except ClassCountMismatch as e:  # the message names the data's classes
        hint = "pass --single-cls to evaluate every class as one, or a --data with the model's classes"
        print(f"uad-val: {e}; {hint}", file=sys.stderr)
        return 2
    except (FileNotFoundError, ValueError, KeyError) as e:
        print(f"uad-val: {load_error_text(e)}", file=sys.stderr)
        return 2
    for note in inputs.notes:
        print(f"uad-val: warning: {note}", file=sys.stderr)
    loader = build_loader(inputs, args.batch, args.workers)  # unusable images: main() reports them
    n_images = len(loader.dataset)  # type: ignore[arg-type]  # a YOLODataset: sized
    # Two torch threads on cores other jobs hold mostly wait for each other: uad-val picks its threads
    # as uad-train does.
    import torch

    from uadlib.engine.data_setup import thread_count

    threads, why = thread_count(args.threads)
    torch.set_num_threads(threads)
    print(f"uad-val: {inputs.describe(n_images)}")  # before the evaluation, which may take a while
    print(f"uad-val: {threads} torch thread(s) ({why})")
    empty = empty_set_note(inputs, loader)
    if empty:  # mAP 0 over nothing is no result: said before the table, which still follows
        print(f"uad-val: warning: {empty}", file=sys.stderr)
    results = evaluate(
        inputs,
        loader,
        conf=args.conf,
        iou=args.iou,
        max_det=args.max_det,
        device=args.device,
        project=args.project,
        name=args.name,
        save_json=args.save_json,
        plots=not args.no_plots,
        protocol=args.protocol,
        progress=not args.quiet,
    )
    _print_results(results)
    return 0


def _print_results(results: ValResults) -> None:
    """The metrics table, the speeds and where the files are."""
    sp = results.speed
    print(results.table)
    print(
        f"Speed: {sp['preprocess']:.1f} ms pre-process, {sp['inference']:.1f} ms inference, "
        f"{sp['nms']:.1f} ms NMS per image"
    )
    print(f"Results saved to {results.save_dir}")


if __name__ == "__main__":
    raise SystemExit(main())
