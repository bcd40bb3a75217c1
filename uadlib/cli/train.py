"""``uad-train``: train a detector from a recipe YAML with ``key=value`` overrides.

uad-train                                       # yolov8n on the synthetic UAD set, paper 000's settings
uad-train recipes/uad-yolov8-synth.yaml epochs=50 batch=16
uad-train model=uad-yolov8-v4.yaml data=configs/data/uad-obstacle.yaml
uad-train --resume runs/train/exp3              # continue an interrupted run exactly
uad-train --defaults                            # print every key with its default
torchrun --nproc_per_node 4 -m uadlib.cli.train recipes/uad-yolov8-synth.yaml   # DDP
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from uadlib.cli.args import (
    OneLineParser,
    add_verbosity_arguments,
    apply_verbosity,
    guarded,
    needs_training_packages,
    one_line,
)

PROG = "uad-train"


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="uad-train",
        description="Train a detector (one YAML holds model, data and hyperparameters).",
        epilog="Keys and defaults: uad-train --defaults; documentation: docs/training.md.",
    )
    parser.add_argument(
        "args",
        nargs="*",
        metavar="CONFIG.yaml | key=value",
        help="an optional recipe YAML first, then overrides such as lr0=0.001 cos_lr=true",
    )
    parser.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR (or from its last.pt)")
    parser.add_argument("--defaults", action="store_true", help="print the default configuration and exit")
    add_verbosity_arguments(parser)
    return parser


@needs_training_packages(PROG)
@guarded(PROG, interrupted="no epoch had finished: nothing to resume")
def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    ns = parser.parse_args(argv)
    apply_verbosity(ns)
    recipe, items = None, list(ns.args)
    if items and "=" not in items[0]:
        recipe = items.pop(0)
    stray = [a for a in items if "=" not in a]
    if stray and not ns.defaults:
        parser.error(f"expected key=value overrides after the recipe, got {stray}")
    # the flags also set the keys they stand for, before the user's own keys (which win for that key)
    items = (["verbose=false", "progress=false"] if ns.quiet else ["verbose=true"] if ns.verbose else []) + items
    # lazy: uadlib.engine imports torch and the models; --help and usage errors must not wait for them
    from uadlib.data.dataset_yaml import DatasetYAMLError
    from uadlib.engine.callbacks import CallbackError
    from uadlib.engine.config import DEFAULTS, TrainConfigError, dump_config, parse_overrides
    from uadlib.engine.guard import NonFiniteLossError
    from uadlib.engine.trainer import Trainer
    from uadlib.models.builder import ConfigError

    if ns.defaults:
        print(dump_config(DEFAULTS), end="")
        return 0
    from uadlib.core.files import RunDirLocked

    try:
        overrides = parse_overrides(items)
        if ns.resume:
            if recipe is not None:
                parser.error("--resume takes its config from the run; do not pass a recipe")
            trainer = Trainer.resume(ns.resume, overrides)
        else:
            trainer = Trainer(recipe, overrides)
        if trainer.finished:
            trainer.fit()  # says the run is complete; nothing is trained or validated again
            return 0
        try:
            run_dir = trainer.fit()
        except KeyboardInterrupt:
            if trainer.run_dir is None or not (trainer.run_dir / "weights" / "last.pt").is_file():
                raise
            # the hint names this run's folder (guarded prints it)
            raise KeyboardInterrupt(
                f"continue with uad-train --resume {trainer.run_dir} (last.pt holds the last finished epoch)"
            ) from None
    except (TrainConfigError, ConfigError, DatasetYAMLError, FileNotFoundError, RunDirLocked) as e:
        print(f"uad-train: error: {one_line(e)}", file=sys.stderr)
        return 2
    except (NonFiniteLossError, CallbackError) as e:  # a diverged run, a failing callback: exit 1
        print(f"uad-train: {e}", file=sys.stderr)
        return 1
    if trainer.ctx is None or trainer.ctx.main:
        from uadlib.engine.run_results import TrainResults

        results = TrainResults.from_run(run_dir)  # what uadlib.train returns, read from the run folder
        if trainer.cfg["verbose"]:
            print(results.summary())
        print(f"results saved to {results.save_dir}")
    return 0


if __name__ == "__main__":  # torchrun -m uadlib.cli.train ... and python -m uadlib.cli.train ...
    sys.exit(main())
