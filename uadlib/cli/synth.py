"""``uad-synth``: write a synthetic dataset folder and its dataset YAML.

uad-synth uad runs/data/synth-uad --n-train 500 --n-val 100 --imgsz 320 --seed 0 [--merge-classes]
uad-synth landing runs/data/synth-landing --n-train 500
uad-synth flight runs/data/synth-flight --n-train 400 --n-val 100 --imgsz 320 --seed 0 [--merge-classes]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uad-synth", description="Generate a synthetic UAV dataset (YOLO format).")
    parser.add_argument(
        "kind",
        choices=("uad", "landing", "flight"),
        help="uad: forward-view obstacles (boxes); landing: top-down landing scenes (oriented boxes); "
        "flight: left views of the 3-D stereo obstacle world of the avoidance simulator (boxes)",
    )
    parser.add_argument("out", help="output folder (holds images/, labels/ and data.yaml)")
    parser.add_argument("--n-train", type=int, default=None, help="training images (default 200; flight: 400)")
    parser.add_argument("--n-val", type=int, default=None, help="validation images (default 50; flight: 100)")
    parser.add_argument("--n-test", type=int, default=0, help="test images (default 0)")
    parser.add_argument(
        "--imgsz", type=int, default=320, help="image side in pixels (default 320); flight: the width of a 4:3 image"
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed; the same seed gives identical files")
    parser.add_argument(
        "--merge-classes",
        action="store_true",
        help="uad and flight: one 'obstacle' class instead of pole/tree/car/person",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from uadlib.data.synth import make_flight_dataset, make_landing_dataset, make_uad_dataset

    common = dict(n_test=args.n_test, imgsz=args.imgsz, seed=args.seed)
    # counts left out take each kind's own default
    common.update({k: v for k, v in (("n_train", args.n_train), ("n_val", args.n_val)) if v is not None})
    if args.kind == "uad":
        path = make_uad_dataset(args.out, merge_classes=args.merge_classes, **common)
    elif args.kind == "flight":
        path = make_flight_dataset(args.out, merge_classes=args.merge_classes, **common)
    else:
        if args.merge_classes:
            build_parser().error("--merge-classes applies to 'uad' and 'flight' only")
        path = make_landing_dataset(args.out, **common)
    print(f"wrote {args.kind} dataset: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
