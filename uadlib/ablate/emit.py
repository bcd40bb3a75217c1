"""Scripts that run a recipe's arms elsewhere: a SLURM job array (one task per arm), or torchrun DDP jobs.

Every task calls ``uad-ablate RECIPE --arm NAME`` with the same results folder; the arms' lock files
keep two tasks off one arm, and ``uad-ablate RECIPE --report`` builds the table once they are done.
"""

from __future__ import annotations

import shlex
from pathlib import Path

from uadlib.ablate.plan import Settings
from uadlib.ablate.recipe import Recipe

DEFAULT_CPUS = 4


def _command(recipe: Recipe, results: Path, settings: Settings, recipe_ref: str) -> list[str]:
    """The ``uad-ablate`` arguments every task shares (the recipe, the results folder, the way of running)."""
    args = [shlex.quote(recipe_ref), "--project", shlex.quote(str(results.parent)), "--name", shlex.quote(results.name)]
    if settings.quick:
        args.append("--quick")
    if settings.paper_data:
        args.append("--paper-data")
    for key, value in settings.overrides:
        args += ["--set", shlex.quote(f"{key}={value}")]
    if settings.seeds is not None:
        args += ["--seeds", ",".join(map(str, settings.seeds))]
    return args


def slurm_script(recipe: Recipe, results: Path, settings: Settings, recipe_ref: str) -> str:
    """A job-array script: task i runs arm i. ``slurm:`` in the recipe adds ``#SBATCH --KEY=VALUE`` lines."""
    results = results.resolve()
    opts = {"cpus-per-task": DEFAULT_CPUS, **recipe.slurm}
    names = " ".join(shlex.quote(a.name) for a in recipe.arms)
    shared = " ".join(_command(recipe, results, settings, recipe_ref))
    lines = [
        "#!/bin/bash",
        f"# uad-ablate: {recipe.title}: one array task per arm, all writing into {results}.",
        "# Submit with sbatch; when every task has ended, build the table with:",
        f"#   uad-ablate {shared} --report",
        f"#SBATCH --job-name={shlex.quote('ablate-' + recipe.name)}",
        f"#SBATCH --array=0-{len(recipe.arms) - 1}",
        f"#SBATCH --output={shlex.quote(str(results / 'slurm-%A_%a.log'))}",
        *(f"#SBATCH --{k}={shlex.quote(str(v))}" for k, v in opts.items()),
        "set -euo pipefail",
        f"ARMS=({names})",
        'ARM="${ARMS[$SLURM_ARRAY_TASK_ID]}"',
        'export OMP_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"',
        f'uad-ablate {shared} --arm "$ARM" --threads "$OMP_NUM_THREADS"',
    ]
    return "\n".join(lines) + "\n"


def torchrun_script(recipe: Recipe, results: Path, settings: Settings, recipe_ref: str) -> str:
    """The arms one after another, each as a DDP job over this machine's GPUs (``NPROC`` overrides the count)."""
    results = results.resolve()
    names = " ".join(shlex.quote(a.name) for a in recipe.arms)
    shared = " ".join(_command(recipe, results, settings, recipe_ref))
    lines = [
        "#!/bin/bash",
        f"# uad-ablate: {recipe.title}: each arm as one torchrun DDP job (the global batch is split over ranks).",
        "# A failed arm is reported and the next one starts; the table is built at the end.",
        "set -uo pipefail",
        'NPROC="${NPROC:-$(nvidia-smi -L 2>/dev/null | wc -l)}"',
        'if [ "$NPROC" -lt 1 ]; then NPROC=1; fi',
        f"for ARM in {names}; do",
        f'  torchrun --standalone --nproc_per_node "$NPROC" -m uadlib.cli.ablate {shared} --arm "$ARM" '
        '|| echo "uad-ablate: arm $ARM ended with an error" >&2',
        "done",
        f"uad-ablate {shared} --report",
    ]
    return "\n".join(lines) + "\n"


EMITTERS = {"slurm": slurm_script, "torchrun": torchrun_script}
