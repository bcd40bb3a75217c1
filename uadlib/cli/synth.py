"""``uad-synth``: write a synthetic dataset folder and its dataset YAML, or synthetic pursuit sequences.

uad-synth uad runs/data/synth-uad --n-train 500 --n-val 100 --imgsz 320 --seed 0 [--merge-classes]
uad-synth landing runs/data/synth-landing --n-train 500
uad-synth flight runs/data/synth-flight --n-train 400 --n-val 100 --imgsz 320 --seed 0 [--merge-classes]
uad-synth pursuit runs/data/synth-pursuit --n-train 400 --n-val 100 --imgsz 320 --seed 0 [--crop-fraction 0.5]
uad-synth pursuit-sequences runs/data/pursuit-seq --n-sequences 8 --n-frames 150 --imgsz 640 --seed 0
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from uadlib.cli.args import (
    OneLineParser,
    add_verbosity_arguments,
    apply_verbosity,
    guarded,
    non_negative_int,
    positive_int,
    unit_interval,
)

KINDS = ("uad", "landing", "flight", "pursuit", "pursuit-sequences")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="uad-synth", description="Generate a synthetic UAV dataset (YOLO format).")
    parser.add_argument(
        "kind",
        choices=KINDS,
        help="uad: forward-view obstacles (boxes); landing: top-down landing scenes (oriented boxes); "
        "flight: left views of the 3-D stereo obstacle world of the avoidance simulator (boxes); "
        "pursuit: drone-pursuit frames and target crops (one class, drone); "
        "pursuit-sequences: pursuit sequences in the single-object-tracking layout (img/, groundtruth_rect.txt)",
    )
    parser.add_argument("out", help="output folder (holds images/, labels/ and data.yaml, or one folder per sequence)")
    parser.add_argument(
        "--n-train", type=non_negative_int, default=None, help="training images (default 200; flight, pursuit: 400)"
    )
    parser.add_argument(
        "--n-val", type=non_negative_int, default=None, help="validation images (default 50; flight, pursuit: 100)"
    )
    parser.add_argument("--n-test", type=non_negative_int, default=0, help="test images (default 0)")
    parser.add_argument(
        "--imgsz",
        type=positive_int,
        default=None,
        help="image side in pixels (default 320); flight, pursuit: the width of a 4:3 image; "
        "pursuit-sequences: the frame width of a 4:3 frame (default 640)",
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="random seed; the same seed gives identical files"
    )
    parser.add_argument(
        "--merge-classes",
        action="store_true",
        help="uad and flight: one 'obstacle' class instead of pole/tree/car/person",
    )
    parser.add_argument(
        "--crop-fraction", type=unit_interval, default=0.5, help="pursuit: share of target crops (default 0.5)"
    )
    parser.add_argument("--n-sequences", type=positive_int, default=8, help="pursuit-sequences: sequences (default 8)")
    parser.add_argument(
        "--n-frames", type=positive_int, default=150, help="pursuit-sequences: frames per sequence (default 150)"
    )
    add_verbosity_arguments(parser)
    return parser


@guarded("uad-synth", "nothing was kept (a dataset is written beside its folder, then moved into place)")
def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    apply_verbosity(args)
    from uadlib.core.files import check_output_folder

    check_output_folder(Path(args.out).parent, "OUT's parent")  # before any image is rendered
    from uadlib.data.synth import make_flight_dataset, make_landing_dataset, make_pursuit_dataset, make_uad_dataset

    if args.merge_classes and args.kind not in ("uad", "flight"):
        parser.error("--merge-classes applies to 'uad' and 'flight' only")
    if args.kind == "pursuit-sequences":
        from uadlib.worlds.pursuit.sequences import write_sequences

        width = args.imgsz or 640
        if width < 16:
            parser.error(f"argument --imgsz: pursuit-sequences need at least 16 px, got {width}")
        try:
            out = write_sequences(args.out, args.n_sequences, args.seed, args.n_frames, (width, width * 3 // 4))
        except (ValueError, FileExistsError) as err:
            parser.error(str(err))
        print(f"wrote {args.n_sequences} pursuit sequences: {out}")
        return 0
    common = dict(n_test=args.n_test, imgsz=args.imgsz or 320, seed=args.seed)
    # counts left out take each kind's own default
    common.update({k: v for k, v in (("n_train", args.n_train), ("n_val", args.n_val)) if v is not None})
    try:
        if args.kind == "uad":
            path = make_uad_dataset(args.out, merge_classes=args.merge_classes, **common)
        elif args.kind == "flight":
            path = make_flight_dataset(args.out, merge_classes=args.merge_classes, **common)
        elif args.kind == "pursuit":
            path = make_pursuit_dataset(args.out, crop_fraction=args.crop_fraction, **common)
        else:
            path = make_landing_dataset(args.out, **common)
    except (ValueError, FileExistsError) as err:
        parser.error(str(err))
    print(f"wrote {args.kind} dataset: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
