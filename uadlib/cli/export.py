"""uad-export WEIGHTS.pt | CONFIG.yaml: export a detector to a verified ONNX file (docs/export.md).

uad-export runs/train/exp/weights/best.pt                     # -> runs/train/exp/weights/best.onnx
uad-export uad-yolov8-v4.yaml --imgsz 480 640 --out v4.onnx   # the landing camera's 640x480 (h w)
uad-export best.pt --half                                     # fp16 -> best-fp16.onnx
uad-export best.pt --int8 --calib configs/data/synth-uad.yaml --calib-images 64
uad-export best.pt --format openvino                          # best.onnx, then best.xml + best.bin (OpenVINO IR)
uad-export best.pt --measure-precision                        # + bf16 / int8 mAP50 against fp32 in the metadata
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from uadlib.cli.args import (
    OneLineParser,
    add_verbosity_arguments,
    apply_verbosity,
    guarded,
    needs_training_packages,
    positive_int,
)

PROG = "uad-export"


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(
        prog=PROG,
        description="Export a detector to ONNX, check it and verify it against PyTorch in onnxruntime.",
        epilog="Documentation: docs/export.md.",
    )
    ap.add_argument(
        "model",
        metavar="WEIGHTS.pt|CONFIG.yaml",
        help="uadlib checkpoint, or a model config (zoo name or YAML path; random weights)",
    )
    ap.add_argument(
        "--imgsz",
        type=positive_int,
        nargs="+",
        default=[640],
        metavar="N",
        help="input size: one value (square) or two (h w); rounded up to the model's max stride",
    )
    size = ap.add_mutually_exclusive_group()
    size.add_argument("--batch", type=positive_int, default=1, help="fixed batch size (default 1)")
    size.add_argument("--dynamic", action="store_true", help="symbolic batch axis")
    ap.add_argument(
        "--opset", type=positive_int, default=None, help="ONNX opset (default 17; 19 for models with deformable convs)"
    )
    ap.add_argument(
        "--deform-op",
        choices=("DeformConv", "GridSample", "GridSampleConv"),
        default=None,
        help="ONNX form of the deformable convs (default: DeformConv from opset 19 on)",
    )
    prec = ap.add_mutually_exclusive_group()
    prec.add_argument("--half", action="store_true", help="fp16 weights and activations (float32 input/output)")
    prec.add_argument("--int8", action="store_true", help="static int8 (QDQ) quantization; needs --calib")
    ap.add_argument("--calib", metavar="DATA.yaml", default=None, help="dataset YAML of the calibration images")
    ap.add_argument(
        "--calib-images", type=positive_int, default=64, metavar="N", help="calibration images (default 64)"
    )
    ap.add_argument(
        "--format",
        choices=("onnx", "openvino"),
        default="onnx",
        help="onnx (default), or openvino: the verified ONNX file, then its OpenVINO IR beside it (NAME.xml + "
        "NAME.bin, the same metadata, verified against onnxruntime); needs pip install 'uadlib[openvino]'",
    )
    ap.add_argument(
        "--measure-precision",
        action="store_true",
        help="evaluate bf16 (OpenVINO) and the int8 export beside the fp32 one against fp32 on the validation "
        "split and record the mAP50s in the files (docs/backends.md)",
    )
    ap.add_argument("--data", metavar="DATA.yaml", default=None, help="--measure-precision: default the checkpoint's")
    ap.add_argument(
        "--out",
        metavar="PATH",
        default=None,
        help="output file (default: beside the weights, or ./NAME.onnx for a config)",
    )
    ap.add_argument("--nc", type=positive_int, default=None, help="class count of a model config")
    ap.add_argument(
        "--threads",
        type=positive_int,
        default=os.cpu_count() or 1,
        help="onnxruntime threads for the latency figure (default: all cores)",
    )
    add_verbosity_arguments(ap)
    return ap


def _imgsz(parser: argparse.ArgumentParser, values: list[int]):
    if len(values) > 2:
        parser.error(f"argument --imgsz: expected one value or two (h w), got {len(values)}")
    return values[0] if len(values) == 1 else tuple(values)


def _summary(report, threads: int) -> list[str]:
    from uadlib.export.verify import ort_latency

    meta, ver = report.metadata, report.verification
    h, w = meta["imgsz"]
    batch = "dynamic batch" if meta["dynamic"] else f"batch {meta['batch']}"
    dcn = meta["deform_op"] or "none"
    lat = ort_latency(report.path, threads)
    rel = ", ".join(f"{k} {v:.2g}" for k, v in ver["relative_error"].items())
    if meta["precision"] == "int8":
        corr = ", ".join(f"{k} {v:.4f}" for k, v in ver["correlation"].items())
        check = (
            f"int8 vs PyTorch fp32 on {ver['images']} calibration images: max |diff| {ver['max_abs_diff']:.3g}; "
            f"relative error {rel}; correlation {corr}"
        )
    else:
        check = (
            f"{meta['precision']} vs PyTorch fp32: max |diff| {ver['max_abs_diff']:.3g}; relative error {rel} "
            f"(bound {ver['tolerance']:g})"
        )
    return [
        f"{PROG}: {meta['source']} ({meta['task']}, nc={meta['nc']}) -> {report.path}",
        f"  {meta['precision']}, opset {meta['opset']}, input {h}x{w} (h x w), {batch}, deformable convs: {dcn}",
        f"  size {report.size_mb:.2f} MB",
        f"  verified: {check}",
        f"  onnxruntime latency {lat['ms']:.1f} ms (batch {lat['batch']}, {lat['threads']} threads, median of 20)",
        f"saved to {report.path}",
    ]


def _one_line(e: Exception) -> str:
    return " ".join(str(e).split()) or type(e).__name__


@needs_training_packages(PROG)
@guarded(PROG)  # an output that cannot be written: one line, exit 2 (the previous file is kept)
def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    apply_verbosity(args)
    imgsz = _imgsz(parser, args.imgsz)
    if args.out is not None and os.path.isdir(args.out):  # --out names the file (the library takes a folder too)
        print(f"{PROG}: error: --out {args.out} is a folder; give the file to write (NAME.onnx)", file=sys.stderr)
        return 2
    if args.int8 and not args.calib:
        print(f"{PROG}: --int8 needs calibration images: add --calib DATA.yaml", file=sys.stderr)
        return 2
    if args.format == "openvino":
        import importlib.util

        if importlib.util.find_spec("openvino") is None:
            print(f"{PROG}: --format openvino needs openvino: pip install 'uadlib[openvino]'", file=sys.stderr)
            return 2
    from uadlib.export import ExportError, VerificationError, export_detector_report

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the report carries export_detector's own warnings
            report = export_detector_report(
                args.model,
                args.out,
                imgsz=imgsz,
                opset=args.opset,
                dynamic=args.dynamic,
                half=args.half,
                batch=args.batch,
                int8=args.int8,
                calib=args.calib,
                calib_images=args.calib_images,
                nc=args.nc,
                deform_op=args.deform_op,
            )
    except ExportError as e:
        print(f"{PROG}: {_one_line(e)}", file=sys.stderr)
        return 2
    except VerificationError as e:
        print(f"{PROG}: verification failed: {_one_line(e)}", file=sys.stderr)
        return 1
    for note in report.warnings:
        print(f"{PROG}: warning: {note}", file=sys.stderr)
    print("\n".join(_summary(report, args.threads)))
    if args.measure_precision:  # before the IR, which copies the records with the rest of the metadata
        rc = _measure(report, args.data)
        if rc:
            return rc
    if args.format == "openvino":
        return _openvino(report.path)
    return 0


def _measure(report, data) -> int:
    """measure_precisions on the fp32 export (this file, or the one beside an int8 export) and its int8 sibling."""
    import importlib.util

    from uadlib.export.precision import measure_precisions, summary

    path, precision = report.path, report.metadata["precision"]
    if precision == "fp16":
        print(f"{PROG}: --measure-precision measures the fp32 and int8 exports, not fp16", file=sys.stderr)
        return 2
    fp32 = path.with_name(path.name.replace("-int8.onnx", ".onnx")) if precision == "int8" else path
    int8 = path if precision == "int8" else path.with_name(f"{path.stem}-int8.onnx")
    if not fp32.is_file() or fp32 == int8:
        print(f"{PROG}: --measure-precision needs the fp32 export {fp32.name} beside {path.name}", file=sys.stderr)
        return 2
    wanted = (("bf16",) if importlib.util.find_spec("openvino") else ()) + (("int8",) if int8.is_file() else ())
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            records = measure_precisions(fp32, data, precisions=wanted, int8_path=int8 if int8.is_file() else None)
    except (ValueError, FileNotFoundError, KeyError) as e:
        print(f"{PROG}: --measure-precision: {_one_line(e)}", file=sys.stderr)
        return 2
    print("  precision checks (recorded in the metadata as precision_checks):")
    print("\n".join(f"    {line}" for line in summary(records)))
    return 0


def _openvino(onnx_path) -> int:
    """The IR of the verified ONNX file beside it, verified against onnxruntime; its summary lines."""
    from uadlib.export.openvino import export_openvino
    from uadlib.export.verify import VerificationError

    try:
        xml, record = export_openvino(onnx_path)
    except VerificationError as e:
        print(f"{PROG}: OpenVINO IR verification failed: {_one_line(e)}", file=sys.stderr)
        return 1
    except ValueError as e:  # a folder where the IR's files go
        print(f"{PROG}: {_one_line(e)}", file=sys.stderr)
        return 2
    rel = ", ".join(f"{k} {v:.2g}" for k, v in record["relative_error"].items())
    bound = f" (bound {record['tolerance']:g})" if "tolerance" in record else ""
    print(f"  OpenVINO IR {xml} (+ {xml.with_suffix('.bin').name}), OpenVINO {record['openvino'].split('-')[0]}")
    print(f"  verified: OpenVINO vs onnxruntime on the probe batch: relative error {rel}{bound}")
    print(f"saved to {xml}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
