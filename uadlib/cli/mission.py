"""``uad-mission``: fly the simulated radar + vision avoidance mission (Bigazzi et al. 2022, Section 3)
in its four variants, print one summary line per run and write the comparison figure.

    uad-mission --out docs/img/mapping_mission.png --seed 0
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from uadlib.cli.args import OneLineParser, add_verbosity_arguments, apply_verbosity, guarded, non_negative_int


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="uad-mission", description="Simulate the radar + vision avoidance mission.")
    parser.add_argument("--out", default="runs/mission/mission.png", help="PNG to write (default %(default)s)")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="random seed of the sensor noise")
    add_verbosity_arguments(parser)
    return parser


@guarded("uad-mission")
def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    apply_verbosity(args)
    from uadlib.core.files import check_output_folder

    check_output_folder(Path(args.out).parent, "--out's folder")  # before the missions are simulated
    from uadlib.sim.mission.loop import mission_summary, mission_variants, run_mission
    from uadlib.sim.mission.plots import plot_missions

    runs = mission_variants(args.seed)
    logs = {}
    for label, cfg in runs.items():
        logs[label] = run_mission(cfg)
        print(f"{label:24s} {mission_summary(logs[label], cfg)}")
    if plot_missions(logs, runs["radar + vision"], args.out) is not None:  # None without matplotlib (warned)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
