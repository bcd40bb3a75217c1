"""uad-info CONFIG: print a model's layer table, parameters and GFLOPs."""

from __future__ import annotations

import argparse
import sys

from uadlib.cli.args import (
    OneLineParser,
    add_verbosity_arguments,
    apply_verbosity,
    needs_training_packages,
    positive_int,
)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="uad-info", description="Summarise a model config or checkpoint.")
    parser.add_argument("config", help="zoo name (e.g. yolov8n.yaml, uad-yolov8-v4.yaml), YAML path or .pt checkpoint")
    parser.add_argument("--nc", type=positive_int, default=None, help="override the number of classes")
    parser.add_argument("--imgsz", type=positive_int, default=640, help="image size for shapes and GFLOPs")
    parser.add_argument("--activation", default=None, help="override the activation, e.g. GELU")
    parser.add_argument("--no-flops", action="store_true", help="skip the GFLOPs count")
    add_verbosity_arguments(parser)
    return parser


@needs_training_packages("uad-info")
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    apply_verbosity(args)

    from uadlib.models import ConfigError, build_model, load_model
    from uadlib.profile import profile

    try:
        if args.config.endswith(".pt"):
            model = load_model(args.config)
        else:
            model = build_model(args.config, nc=args.nc, activation=args.activation)
    except (ConfigError, FileNotFoundError, ValueError, KeyError) as e:
        print(f"uad-info: {e}", file=sys.stderr)
        return 2
    print(model.info(args.imgsz, verbose=False))
    if not args.no_flops:
        p = profile(model, imgsz=args.imgsz)
        print(
            f"GFLOPs @ {args.imgsz}: {p['gflops']:.2f} (all operators), {p['gflops_conv']:.2f} "
            f"(conv/linear modules only, the papers' convention); size {p['size_mb_fp16']:.2f} MB fp16, "
            f"{p['size_mb_fp32']:.2f} MB fp32"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
