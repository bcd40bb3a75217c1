"""``uad-ablate``: the papers' ablation and comparison tables from one recipe.

uad-ablate paper000-table3.yaml --quick            # a smoke run of a shipped recipe (few epochs, small images)
uad-ablate paper000-table3.yaml --jobs 2           # two arms at a time, the cores split between them
uad-ablate paper000-table3.yaml --arm V4           # one arm (what a SLURM array task runs)
uad-ablate paper000-table3.yaml --emit slurm       # write the job-array script into the results folder
uad-ablate paper000-table3.yaml --report           # build table.md / table.csv from what the folder holds
torchrun --nproc_per_node 4 -m uadlib.cli.ablate paper000-table3.yaml --arm V4   # one arm with DDP
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from uadlib.cli.args import (
    OneLineParser,
    add_verbosity_arguments,
    apply_verbosity,
    guarded,
    needs_training_packages,
    positive_int,
)

PROG = "uad-ablate"

EPILOG = """\
Running a recipe again resumes it: finished arms are reused, interrupted ones continue from their
last.pt. Results go to PROJECT/NAME (default runs/ablate/<recipe name>, with -quick / -paper for
those modes). Exit status 2: a bad recipe or option; 1: some arm failed (its row says why).
Recipe format and outputs: docs/ablate.md.
"""


def build_parser() -> OneLineParser:
    ap = OneLineParser(
        prog=PROG,
        description="Train, evaluate and profile every arm of an ablation recipe; write its table.",
        epilog=EPILOG,
    )
    ap.add_argument("recipe", help="ablation recipe YAML, or the name of one in recipes/ablate")
    ap.add_argument("--arm", help="run only this arm")
    ap.add_argument("--jobs", type=positive_int, default=1, help="arms run at once as separate processes (default 1)")
    ap.add_argument("--threads", type=positive_int, default=None, help="CPU threads in all (default: usable cores)")
    ap.add_argument("--quick", action="store_true", help="the recipe's quick settings: few epochs, small images")
    ap.add_argument("--paper-data", action="store_true", help="train on the recipe's paper_data (the paper's set)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a training key for every arm (epochs=30); repeatable; the default folder name records it",
    )
    ap.add_argument(
        "--seeds",
        default=None,
        metavar="N|S,S,...",
        help="train N seeds (0..N-1) or the listed ones instead of the recipe's; the default folder name records it",
    )
    ap.add_argument("--report", action="store_true", help="only build the table from the results folder")
    ap.add_argument("--emit", choices=("slurm", "torchrun"), help="write a script that runs the arms elsewhere")
    ap.add_argument("--device", default=None, help="cpu, 0, cuda:0 ... (default: the recipe's, else CUDA if present)")
    ap.add_argument("--project", default="runs/ablate", help="parent of results folders (default runs/ablate)")
    ap.add_argument("--name", default=None, help="results folder name (default: the recipe's name)")
    add_verbosity_arguments(ap)
    return ap


@needs_training_packages(PROG)
@guarded(PROG, interrupted="run the same command again to resume (finished arms are kept)")
def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    ns = ap.parse_args(argv)
    apply_verbosity(ns)
    if ns.report and (ns.emit or ns.arm):
        ap.error("--report builds the table of every arm; it takes neither --arm nor --emit")
    # lazy: torch and the models load only after the arguments parsed, so --help and usage errors are instant
    from uadlib.ablate import RecipeError, emit, run
    from uadlib.ablate.table import collect
    from uadlib.cli.args import one_line

    try:
        if ns.emit:
            script = emit(
                ns.recipe,
                ns.emit,
                quick=ns.quick,
                paper_data=ns.paper_data,
                overrides=ns.set,
                seeds=ns.seeds,
                project=ns.project,
                name=ns.name,
            )
            print(f"uad-ablate: wrote {script}")
            return 0
        results = run(
            ns.recipe,
            arm=ns.arm,
            jobs=ns.jobs,
            quick=ns.quick,
            paper_data=ns.paper_data,
            overrides=ns.set,
            seeds=ns.seeds,
            report=ns.report,
            project=ns.project,
            name=ns.name,
            threads=ns.threads,
            device=ns.device,
        )
    except RecipeError as e:
        print(f"uad-ablate: error: {one_line(e)}", file=sys.stderr)
        return 2
    if ns.report:
        return 0
    from uadlib.ablate.runner import load_state

    recipe, _ = load_state(results)
    rows = [r for r in collect(recipe, results) if ns.arm in (None, r["arm"])]
    failed = [r["arm"] for r in rows if r["status"] == "failed"]
    if failed:
        print(f"uad-ablate: failed arms: {', '.join(failed)} (see {results}/arms/NAME/error.txt)", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":  # torchrun -m uadlib.cli.ablate ... and python -m uadlib.cli.ablate ...
    sys.exit(main())
