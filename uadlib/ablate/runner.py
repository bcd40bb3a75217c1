"""Run a recipe: every arm (or one), in this process or as a pool of processes, then the table.

The results folder holds ``ablate.json`` (the recipe and the way it is run, so that the pool's
children and later ``--report`` calls read the same), ``arms/NAME/`` per arm (see
:mod:`uadlib.ablate.arm`), ``table.md``, ``table.csv``, ``curves.csv``, ``plot.png`` and
``curves.png``. Running a recipe again resumes it: finished seeds are reused, interrupted ones
continue from their last.pt.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import yaml

from uadlib.ablate.arm import arm_dir, profile_arm, read_json, run_arm
from uadlib.ablate.emit import EMITTERS
from uadlib.ablate.plan import Settings, apply_settings, arm_config, make_settings, results_dir
from uadlib.ablate.progress import Progress, duration
from uadlib.ablate.recipe import Recipe, RecipeError, parse_recipe, read_recipe
from uadlib.ablate.table import collect, significance_lines, write_table
from uadlib.core.files import RunDirLocked, RunLock, check_output_folder, check_run_name, write_json
from uadlib.core.log import get_logger
from uadlib.engine.data_setup import locate_data
from uadlib.engine.distributed import select_device
from uadlib.models.builder import ConfigError
from uadlib.models.zoo import locate as locate_model

LOG = get_logger(__name__)

POLL_S = 1.0
STATE_FILE = "ablate.json"


def load(recipe: Recipe | str | os.PathLike) -> Recipe:
    return recipe if isinstance(recipe, Recipe) else read_recipe(recipe)


def preflight(
    recipe: Recipe, names: Sequence[str], settings: Settings, check_devices: bool = False
) -> list[tuple[str, int, int]]:
    """Resolve every arm's configuration before anything trains (a bad key stops the recipe, not one arm);
    ``check_devices``: the arms' ``device`` keys too (not for a script that runs elsewhere).

    Returns the ``(arm, seed, epochs)`` units in run order.
    """
    units = []
    for name in names:
        arm = recipe.arm(name)
        if isinstance(arm.model, str):
            try:
                locate_model(arm.model)
            except ConfigError as e:
                raise RecipeError(f"{recipe.source or recipe.name}: arm {name!r}: key 'model': {e}") from None
        for seed in recipe.seeds:
            cfg = arm_config(recipe, arm, seed, settings)
            units.append((name, seed, int(cfg["epochs"])))
        if check_devices:
            check_device(cfg.get("device"), f"{recipe.source or recipe.name}: arm {name!r}: key 'device'")
        try:
            locate_data(cfg["data"])  # a misspelt dataset stops the recipe here, not every arm in turn
        except FileNotFoundError as e:
            raise RecipeError(f"{recipe.source or recipe.name}: arm {name!r}: {e}") from None
    return units


def _results_dir(
    recipe: Recipe, settings: Settings, project: str | os.PathLike, name: str | None, check: bool = True
) -> Path:
    """The results folder; ``check``: refuse one that cannot take files now, before any arm starts
    (:class:`uadlib.core.files.OutputPathError`), and a ``--name`` that leaves ``--project``."""
    if name is not None:
        check_run_name(name)
    results = results_dir(recipe, settings, project, name)
    if check:
        check_output_folder(results, "--project")
    return results


def check_device(device: str | None, what: str = "--device") -> None:
    """A device is checked once, before any arm starts: a missing GPU would otherwise fail every arm."""
    if device in (None, ""):
        return
    try:
        select_device(device)
    except ValueError as e:
        raise RecipeError(f"{what}: {e}") from None


def _save_state(recipe: Recipe, results: Path, settings: Settings) -> None:
    state = {
        "recipe": recipe.source,
        "quick": settings.quick,
        "paper_data": settings.paper_data,
        "overrides": dict(settings.overrides),
        "seeds": None if settings.seeds is None else list(settings.seeds),
        "raw": recipe.raw,
    }
    write_json(results / STATE_FILE, state)


def load_state(results: Path) -> tuple[Recipe, Settings]:
    """The recipe and settings a results folder was made with (what a pool's child runs)."""
    state = read_json(Path(results) / STATE_FILE)
    if state is None:
        raise RecipeError(f"{results}: no {STATE_FILE}; not an ablation results folder")
    recipe = read_recipe(state["recipe"]) if state.get("recipe") else parse_recipe(state["raw"], where=str(results))
    settings = make_settings(
        recipe, bool(state["quick"]), bool(state["paper_data"]), state.get("overrides") or {}, state.get("seeds")
    )
    return apply_settings(recipe, settings), settings


def run(
    recipe: Recipe | str | os.PathLike,
    *,
    arm: str | None = None,
    jobs: int = 1,
    quick: bool = False,
    paper_data: bool = False,
    overrides: Any = None,
    seeds: Any = None,
    report: bool = False,
    project: str | os.PathLike = "runs/ablate",
    name: str | None = None,
    threads: int | None = None,
    device: str | None = None,
    printer: Callable[[str], None] = LOG.info,
) -> Path:
    """Train, evaluate and profile the recipe's arms (``arm``: just that one); returns the results folder.

    ``overrides`` (a mapping or ``key=value`` texts) sets training keys for every arm (``--set``);
    ``seeds`` (a count or a list) replaces the recipe's seeds (``--seeds``).
    ``jobs`` > 1 runs that many arms at once as child processes with the threads split between them
    (``threads``: the total, default the usable cores). ``report`` only builds the table from what
    the folder holds. The folder gets ``table.md`` and ``table.csv`` either way.
    """
    recipe = load(recipe)
    settings = make_settings(recipe, quick, paper_data, overrides, seeds)
    recipe = apply_settings(recipe, settings)
    results = _results_dir(recipe, settings, project, name, check=not report)
    names = [recipe.arm(arm).name] if arm else [a.name for a in recipe.arms]
    if not report:
        check_device(device)
    units = preflight(recipe, names, settings, check_devices=device is None and not report)
    if int(os.environ.get("RANK", "0")) != 0:  # a torchrun rank besides 0: train, leave the rest to rank 0
        run_arm(recipe, names[0], results, settings, threads=threads, device=device, profile=False)
        return results
    if report and not results.is_dir():  # a report never makes a folder: there would be nothing in it
        raise RecipeError(
            f"--report: no results folder {results}; run the recipe first, or name its folder with --name"
        )
    results.mkdir(parents=True, exist_ok=True)
    _save_state(recipe, results, settings)
    if not report:
        _train(recipe, names, units, results, settings, jobs, threads, device, printer)
    paths = write_table(recipe, results)
    printer(
        f"uad-ablate: table in {paths['md']} and {paths['csv']}"
        + (f", plot {paths['plot']}" if "plot" in paths else "")
        + (f", curves {paths['curves_plot']}" if "curves_plot" in paths else "")
    )
    for line in significance_lines(collect(recipe, results)):
        printer(f"uad-ablate: {line}")
    return results


def _train(
    recipe: Recipe,
    names: list[str],
    units: list[tuple[str, int, int]],
    results: Path,
    settings: Settings,
    jobs: int,
    threads: int | None,
    device: str | None,
    printer: Callable[[str], None],
) -> None:
    jobs = max(1, min(jobs, len(names)))
    per_job = threads
    if jobs > 1:
        from uadlib.engine.data_setup import usable_cores

        per_job = max(1, (threads or usable_cores()) // jobs)
    where = f"{len(names)} arm(s) x {len(recipe.seeds)} seed(s) into {results}"
    how = f"{jobs} jobs, {per_job} thread(s) each" if jobs > 1 else "one process"
    printer(f"uad-ablate: {recipe.title}: {where} ({how})")
    progress = Progress(units, jobs=jobs, printer=printer)
    t0 = time.perf_counter()
    if jobs == 1:
        for name in names:
            status = run_arm(recipe, name, results, settings, threads=per_job, device=device, on_epoch=progress.update)
            _say(status, printer)
    else:
        for status in _pool(names, results, jobs, per_job, device, progress):
            _say(status, printer)
        _profile_pending(recipe, names, results, printer)  # timed now, with no training beside it
    printer(f"uad-ablate: {len(names)} arm(s) in {duration(time.perf_counter() - t0)}")


def _say(status: dict[str, Any], printer: Callable[[str], None]) -> None:
    if status["state"] != "done":
        printer(f"uad-ablate: arm {status['arm']} {status['state']}: {status.get('error', '')}")


def _pool(
    names: list[str], results: Path, jobs: int, threads: int | None, device: str | None, progress: Progress
) -> list[dict[str, Any]]:
    """Up to ``jobs`` children (``python -m uadlib.ablate.worker``) at once; their statuses as they end."""
    queue, out = list(names), []
    running: dict[str, tuple[subprocess.Popen, Any]] = {}
    env = {**os.environ, "OMP_NUM_THREADS": str(threads or 1)}
    try:
        while queue or running:
            while queue and len(running) < jobs:
                name = queue.pop(0)
                folder = arm_dir(results, name)
                folder.mkdir(parents=True, exist_ok=True)
                cmd = [sys.executable, "-m", "uadlib.ablate.worker", str(results), name, "--threads", str(threads or 1)]
                if device is not None:
                    cmd += ["--device", device]
                log = open(folder / "log.txt", "a", encoding="utf-8")
                running[name] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env), log)
            time.sleep(POLL_S)
            progress.scan(lambda a: arm_dir(results, a))
            for name, (proc, log) in list(running.items()):
                if proc.poll() is not None:
                    log.close()
                    del running[name]
                    out.append(_after_child(results, name, proc.returncode))
    finally:  # interrupted: stop the children this pool started, and only them
        _stop_children(running)
    return out


def _stop_children(running: dict[str, tuple[subprocess.Popen, Any]], grace_s: float = 60.0) -> None:
    """Interrupt the children still running as Ctrl-C would: each marks its arm interrupted and exits
    quietly (:mod:`uadlib.ablate.worker`); one that does not within ``grace_s`` is killed."""
    for proc, _ in running.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc, log in running.values():
        try:
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


def _after_child(results: Path, name: str, returncode: int) -> dict[str, Any]:
    """The child's status; a child that died without writing one (killed, out of memory) is marked failed."""
    folder = arm_dir(results, name)
    status = read_json(folder / "status.json") or {"arm": name, "state": "pending"}
    if returncode != 0 and status.get("state") in ("running", "pending"):
        try:
            with RunLock(folder):
                status = {**status, "arm": name, "state": "failed", "error": f"worker exit status {returncode}"}
                write_json(folder / "status.json", status)
        except RunDirLocked:
            pass
    return {"arm": name, **status}


def _profile_pending(recipe: Recipe, names: list[str], results: Path, printer: Callable[[str], None]) -> None:
    for name in names:
        folder = arm_dir(results, name)
        status = read_json(folder / "status.json") or {}
        if status.get("state") != "done" or (folder / "profile.json").is_file():
            continue
        try:
            with RunLock(folder):
                profile_arm(recipe, name, results)
        except RunDirLocked:
            pass
        except Exception as e:  # a failed count is reported in the output; the table shows no profile
            printer(f"uad-ablate: arm {name}: profiling failed: {e}")


def emit(
    recipe: Recipe | str | os.PathLike,
    kind: str,
    *,
    quick: bool = False,
    paper_data: bool = False,
    overrides: Any = None,
    seeds: Any = None,
    project: str | os.PathLike = "runs/ablate",
    name: str | None = None,
) -> Path:
    """Write ``RESULTS/KIND.sh`` (``slurm`` job array or ``torchrun`` jobs) and return its path."""
    if kind not in EMITTERS:
        raise RecipeError(f"--emit: expected one of {', '.join(EMITTERS)}, got {kind!r}")
    recipe = load(recipe)
    settings = make_settings(recipe, quick, paper_data, overrides, seeds)
    recipe = apply_settings(recipe, settings)
    preflight(recipe, [a.name for a in recipe.arms], settings)
    results = _results_dir(recipe, settings, project, name)
    results.mkdir(parents=True, exist_ok=True)
    _save_state(recipe, results, settings)
    ref = recipe.source
    if ref is None:  # a recipe built in memory: the tasks read the copy written here
        copy = results / "recipe.yaml"
        copy.write_text(yaml.safe_dump(recipe.raw, sort_keys=False), encoding="utf-8")
        ref = str(copy.resolve())
    script = results / f"{kind}.sh"
    script.write_text(EMITTERS[kind](recipe, results, settings, ref), encoding="utf-8")
    script.chmod(0o755)
    return script
