"""uad-val MODEL [--data DATA.yaml] [--single-cls] [--protocol yolo|coco|both]: evaluate a checkpoint or ONNX detector.

A checkpoint written by uad-train is evaluated, by default, on the data it was trained on and with
its single-class setting; --data and --single-cls / --no-single-cls override them. A dataset
whose class count differs from the model's is refused (exit status 2) unless evaluated single-class.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uadlib.cli.args import OneLineParser, non_negative_int, positive_int, unit_interval

PROTOCOLS = ("yolo", "coco", "both")  # uadlib.engine.validator.VAL_PROTOCOLS, kept here so --help stays torch-free

EPILOG = """\
defaults: a .pt checkpoint from uad-train is evaluated on its training data (the dataset YAML it
recorded) and as single-class when it was trained with single_cls; an ONNX file or a checkpoint
without that record uses the synthetic UAD set (4 classes). Exit status 2: unreadable model or
data, an empty split, or class counts that differ (the message names both).
"""


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(
        prog="uad-val",
        description=__doc__.splitlines()[0],
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("model", help="uadlib checkpoint (.pt) or ONNX file exported by uadlib (.onnx)")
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
        type=positive_int,
        default=None,
        help="input size (default: the ONNX file's, else the checkpoint's training imgsz, else 640)",
    )
    ap.add_argument("--batch", type=positive_int, default=16)
    ap.add_argument("--conf", type=unit_interval, default=0.001, help="confidence threshold before NMS")
    ap.add_argument("--iou", type=unit_interval, default=0.7, help="NMS IoU threshold")
    ap.add_argument("--max-det", type=positive_int, default=300)
    ap.add_argument("--workers", type=non_negative_int, default=2)
    ap.add_argument("--device", default="cpu")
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
    return ap


def _load(model_path: str, device: str):
    """(model, what the checkpoint records of its training: ``dataset`` and ``train_args``)."""
    # lazy: torch (and onnxruntime for .onnx) load only after the arguments parsed, so --help is instant
    if model_path.endswith(".onnx"):
        from uadlib.engine.onnx_backend import OnnxDetector

        model = OnnxDetector(model_path)  # uad-export records the checkpoint's dataset in the file
        return model, dict(model.runtime.metadata.get("dataset") or {}), {}
    from uadlib.engine.data_setup import trained_on
    from uadlib.models.checkpoint import model_from_checkpoint, read_checkpoint

    ckpt = read_checkpoint(model_path)
    return model_from_checkpoint(ckpt, source=model_path).to(device), trained_on(ckpt), ckpt.get("train_args")


def _default_imgsz(model, train_args: dict | None) -> int:
    """The ONNX file's input size, else the checkpoint's training size, else 640."""
    fixed = getattr(model, "imgsz", None)
    if fixed:
        return int(fixed[0])
    return int((train_args or {}).get("imgsz") or 640)


def _check_args(args: argparse.Namespace) -> str | None:
    """The first option out of range that its argument type cannot check, as a one-line message (None when all
    are usable)."""
    checks = [
        ("--imgsz", args.imgsz, args.imgsz is None or args.imgsz >= 32, "an integer >= 32"),
        ("--protocol", repr(args.protocol), args.protocol in PROTOCOLS, f"one of {', '.join(PROTOCOLS)}"),
    ]
    for flag, value, ok, expected in checks:
        if not ok:
            return f"{flag}: expected {expected}, got {value}"
    return None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    problem = _check_args(args)
    if problem:
        print(f"uad-val: {problem}", file=sys.stderr)
        return 2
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
    from uadlib.core.files import increment_path
    from uadlib.core.letterbox import round_to_stride
    from uadlib.data import YOLODataset, build_dataloader
    from uadlib.engine.checkpoints import load_error_text
    from uadlib.engine.data_setup import eval_dataset
    from uadlib.engine.validator import ClassCountMismatch, check_class_count, validate

    try:
        model, trained, train_args = _load(args.model, args.device)
        data = eval_dataset(args.data, args.single_cls, trained)
        check_class_count(
            model.nc, data["nc"], data["single_cls"], model_label=args.model, data_label=str(data["yaml_file"])
        )
    except ClassCountMismatch as e:
        hint = "pass --single-cls to evaluate every class as one, or a --data with the model's classes"
        print(f"uad-val: {e} ({', '.join(data['names'])}); {hint}", file=sys.stderr)
        return 2
    except (FileNotFoundError, ValueError, KeyError) as e:
        print(f"uad-val: {load_error_text(e)}", file=sys.stderr)
        return 2
    images = data.get(args.split)
    if not images:
        print(f"uad-val: {data['yaml_file']}: split {args.split!r} is empty or missing", file=sys.stderr)
        return 2
    imgsz = args.imgsz or _default_imgsz(model, train_args)
    stride = getattr(model, "stride", None)
    if stride is not None and not getattr(model, "imgsz", None):  # an ONNX file's size is fixed
        imgsz, note = round_to_stride(imgsz, int(max(float(s) for s in stride)), "--imgsz")
        if note:
            print(f"uad-val: warning: {note}", file=sys.stderr)
    task = getattr(model, "task", "detect")
    dataset = YOLODataset(
        images,
        imgsz=imgsz,
        task=task,
        augment=False,
        nc=None if data["single_cls"] else data["nc"],
        single_cls=data["single_cls"],
        name=args.split,
    )
    loader = build_dataloader(dataset, args.batch, workers=args.workers, shuffle=False)
    save_dir = increment_path(Path(args.project) / args.name)
    single = " as one class" if data["single_cls"] else ""
    print(f"uad-val: {args.model} on {data['yaml_file']} ({args.split}, {len(dataset)} images{single}), imgsz {imgsz}")
    try:
        validate(
            model,
            loader,
            names=data["names"],
            conf=args.conf,
            iou=args.iou,
            max_det=args.max_det,
            device=args.device,
            save_dir=save_dir,
            plots=not args.no_plots,
            save_json=args.save_json,
            obb=task == "obb",
            progress=True,
            single_cls=data["single_cls"],
            protocol=args.protocol,
        )
    except BaseException:
        if save_dir.is_dir() and not any(save_dir.iterdir()):
            save_dir.rmdir()  # a failed validation leaves no empty run folder behind
        raise
    print(f"Results saved to {save_dir}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
