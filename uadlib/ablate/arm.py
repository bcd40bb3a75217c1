"""One arm: train every seed (or continue it from its last.pt), evaluate its best.pt, profile the model.

An arm is the unit of work (one process, one SLURM task, one torchrun job): it owns
``RESULTS/arms/NAME`` through a lock file for as long as it runs, so two processes never write the
same arm. Each seed is a ``uad-train`` run folder ``arms/NAME/seedK`` with ``ablate.json`` (the
configuration's fingerprint), and ``eval.json`` once evaluated; the arm keeps ``profile.json`` and
``status.json`` (done, failed with the error, interrupted by Ctrl-C, or running). A finished seed is
reused, an interrupted one resumes from its last.pt, and a seed whose recipe changed since is refused.
A disk that takes no more files (full, read-only) stops the whole recipe rather than failing arm
after arm.
"""

from __future__ import annotations

import csv
import errno
import json
import os
import socket
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from uadlib.ablate.plan import Settings, arm_config, differences, fingerprint
from uadlib.ablate.recipe import Recipe, RecipeError
from uadlib.ablate.stats import plateau_at
from uadlib.core.files import RunDirLocked, RunLock, write_json
from uadlib.engine.config import epoch_budget
from uadlib.engine.trainer import Trainer

EpochCallback = Callable[[str, int, int, int, float], None]  # arm, seed, epochs done, epochs, seconds
ARMS = "arms"


class ArmChanged(RecipeError):
    """An arm's existing results were made with another configuration than the recipe's now."""


def _epoch_callbacks(
    run: Path, plateau: dict[str, Any] | None, report: Callable[[int, int, float], None] | None
) -> dict[str, Callable[..., None]]:
    """The trainer callback of an arm-seed: progress to the runner, and the plateau stop."""

    def on_epoch_end(trainer: Trainer, info: dict[str, Any]) -> None:
        if report is not None:
            report(int(info["epoch"]), int(info["epochs"]), float(info["seconds"]))
        # after the epoch's checkpoint; recorded before the run ends, so a resume after a kill here stops too
        if plateau is not None and plateau_epoch(run, plateau) is not None:
            write_json(run / PLATEAU_FILE, {"epoch": int(info["epoch"]), **plateau})
            trainer.stop = True

    return {"on_epoch_end": on_epoch_end}


PLATEAU_FILE = "plateau.json"


def results_rows(run: Path) -> list[dict[str, str]]:
    """The rows of a run's results.csv, one per epoch (empty when it has none yet)."""
    try:
        with (run / "results.csv").open(encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        return []


def curve(run: Path, rows: list[dict[str, str]] | None = None) -> list[tuple[int, float, float]]:
    """``(epoch, mAP50, mAP50-95)`` of every epoch in a run's results.csv (``rows`` when already read)."""
    out = []
    for r in results_rows(run) if rows is None else rows:
        try:
            out.append((int(r["epoch"]), float(r["metrics/mAP50"]), float(r["metrics/mAP50-95"])))
        except (KeyError, ValueError, TypeError):
            continue
    return out


def plateau_epoch(run: Path, plateau: dict[str, Any]) -> int | None:
    """The epoch at which the run's curve first met the plateau criterion (:func:`plateau_at`), None if it
    has not (yet)."""
    column = 1 if plateau["metric"] == "mAP50" else 2
    values = [row[column] for row in curve(run)]
    return plateau_at(values, plateau["window"], plateau["tolerance"], plateau.get("min_epochs", 0))


def train_seconds(rows: list[dict[str, str]]) -> float:
    """The wall-clock seconds of a run's epochs (training and validation), from its results.csv rows."""
    return float(sum(float(r.get("time") or 0.0) for r in rows))


def train_cpu_seconds(rows: list[dict[str, str]]) -> float | None:
    """The training process's CPU seconds over a run's epochs (``time/cpu``, which pauses and other jobs on
    the machine leave out); None when an epoch lacks it (logged by newer versions only)."""
    if not all(r.get("time/cpu") for r in rows):
        return None
    return float(sum(float(r["time/cpu"]) for r in rows))


def final_train_loss(rows: list[dict[str, str]], window: int) -> float | None:
    """The summed training losses (every ``train/*_loss`` column) averaged over a run's last ``window``
    epochs: how closely the model fits its training set where it stopped. None without such columns."""
    last = rows[-window:]
    keys = [k for k in (last[0] if last else {}) if k.startswith("train/") and k.endswith("_loss")]
    try:
        sums = [sum(float(r[k]) for k in keys) for r in last]
    except (KeyError, TypeError, ValueError):
        return None
    return sum(sums) / len(sums) if keys else None


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def arm_dir(results: Path, name: str) -> Path:
    return Path(results) / ARMS / name


def _rank() -> int:
    return int(os.environ.get("RANK", "0"))


def run_arm(
    recipe: Recipe,
    name: str,
    results: Path,
    settings: Settings,
    *,
    threads: int | None = None,
    device: str | None = None,
    profile: bool = True,
    on_epoch: EpochCallback | None = None,
) -> dict[str, Any]:
    """Run arm ``name`` into ``results``; returns its status (``state``: done, failed or busy).

    A failure inside the arm (a model that does not build, a loss that diverges ...) is recorded in
    ``status.json`` and ``error.txt`` and returned, not raised, so that the other arms go on. Ctrl-C
    and a full or read-only disk are recorded (``interrupted`` / ``failed``) and raised: they stop every
    arm. Under torchrun every rank trains; rank 0 alone locks, evaluates, profiles and writes the status.
    """
    recipe.arm(name)  # an unknown arm is the caller's error: raise it
    folder = arm_dir(results, name)
    main = _rank() == 0
    lock = None
    if main:
        try:
            lock = RunLock(folder)
        except RunDirLocked as e:
            return {"arm": name, "state": "busy", "error": str(e)}
    stop: BaseException | None = None  # what ends the whole recipe, raised once the status says so
    try:
        status = {"arm": name, "state": "running", "pid": os.getpid(), "host": socket.gethostname()}
        if main:
            write_json(folder / "status.json", {**status, "started": time.time()})
        try:
            fresh = False
            for seed in recipe.seeds:
                record = run_seed(
                    recipe, name, seed, results, settings, threads=threads, device=device, on_epoch=on_epoch
                )
                fresh = fresh or record is None or not record.get("reused", False)
            # a finished arm run again costs nothing: its counts are kept unless a seed was trained now
            if main and profile and (fresh or not (folder / "profile.json").is_file()):
                profile_arm(recipe, name, results)
            status.update(state="done", error="")
        except KeyboardInterrupt as e:  # a user stop stops all; the status says so, not "running" with a dead pid
            status.update(state="interrupted", error="")
            stop = e
        except (Exception, torch.cuda.OutOfMemoryError) as e:
            status.update(state="failed", error=_one_line(e))
            stop = e if out_of_room(e) else None  # a full or read-only disk: every other arm would fail alike
            if main and stop is None:
                (folder / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        if main:
            _write_status(folder, {**status, "finished": time.time()}, quiet=stop is not None)
        if stop is not None:
            raise stop
        return status
    finally:
        if lock is not None:
            lock.release()


_NO_ROOM = frozenset(getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EROFS") if hasattr(errno, n))


def out_of_room(error: BaseException) -> bool:
    """Whether ``error`` (or the error it arose from) is a disk that takes no more files."""
    cause = error if isinstance(error, OSError) else error.__context__
    return isinstance(cause, OSError) and cause.errno in _NO_ROOM


def _write_status(folder: Path, status: dict[str, Any], quiet: bool) -> None:
    """status.json; ``quiet``: a failure to write it (the disk that stopped the arm is full) is not the news."""
    try:
        write_json(folder / "status.json", status)
    except OSError:
        if not quiet:
            raise


def _one_line(e: BaseException, limit: int = 300) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    text = f"{type(e).__name__}: {text}" if not isinstance(e, (RecipeError, ValueError)) else text
    return text if len(text) <= limit else text[: limit - 3] + "..."


def run_seed(
    recipe: Recipe,
    name: str,
    seed: int,
    results: Path,
    settings: Settings,
    *,
    threads: int | None = None,
    device: str | None = None,
    on_epoch: EpochCallback | None = None,
) -> dict[str, Any] | None:
    """Train (or reuse, or continue) one seed of an arm and evaluate it; its eval record (rank 0), else None."""
    cfg = arm_config(recipe, recipe.arm(name), seed, settings)
    # The plateau stop changes what a seed computes, so it is part of the fingerprint (absent: as before).
    # Its min_epochs only delays the stop: a seed stopped before a raised min_epochs trains on exactly as
    # one that never stopped there, so it is left out, and a seed trained past where the rule now stops
    # it is refused instead.
    rule = None if recipe.plateau is None else {k: v for k, v in recipe.plateau.items() if k != "min_epochs"}
    recorded = {**cfg, "plateau": rule} if rule is not None else cfg
    digest = fingerprint(recorded)
    folder = arm_dir(results, name)
    run = folder / f"seed{seed}"
    meta = read_json(run / "ablate.json")
    if meta is not None and meta.get("fingerprint") != digest:
        changed = "; ".join(differences(meta.get("config", {}), recorded)[:3]) or "the configuration"
        raise ArmChanged(f"{run} was trained with another configuration ({changed}); remove it or use another --name")
    if recipe.plateau is not None and (stop := plateau_epoch(run, recipe.plateau)) is not None:
        if stop < (trained := len(curve(run))):
            raise ArmChanged(
                f"{run} trained {trained} epochs, past epoch {stop} where the recipe's plateau rule stops it; "
                "remove it or use another --name"
            )
    stale_stop = stale_plateau(run, recipe.plateau)
    done = read_json(run / "eval.json")
    if done is not None and _current(done, digest, run) and not (stale_stop or _can_train_on(done, cfg)):
        if done.get("protocol", "yolo") != recipe.protocol and _rank() == 0:  # trained: only the evaluation changes
            done = {"fingerprint": digest, "seed": seed, **evaluate(run, cfg, recipe.split, threads, recipe.protocol)}
            write_json(run / "eval.json", done)
        if on_epoch is not None:
            on_epoch(name, seed, cfg["epochs"], cfg["epochs"], 0.0)
        return {**done, "reused": True}
    runtime: dict[str, Any] = {"threads": threads} if threads else {}
    if device is not None:
        runtime["device"] = device
    if stale_stop and _rank() == 0:  # the evaluation of the stopped seed goes first: it no longer describes it
        (run / "eval.json").unlink(missing_ok=True)
        (run / PLATEAU_FILE).unlink()
    if stale_stop or not (run / PLATEAU_FILE).is_file():  # a seed at its plateau before a kill is not trained on
        _train_seed(run, folder, cfg, recorded, digest, recipe.plateau, runtime, on_epoch, name, seed)
    if _rank() != 0:
        return None
    record = {
        "fingerprint": digest,
        "seed": seed,
        **evaluate(run, cfg, recipe.split, threads, recipe.protocol),
        **training_record(run, cfg),
    }
    write_json(run / "eval.json", record)
    return record


def _current(record: dict[str, Any], digest: str, run: Path) -> bool:
    """Whether an eval record is of this configuration and of the seed as it stands."""
    return record.get("fingerprint") == digest and describes(record, run)


def describes(record: dict[str, Any], run: Path) -> bool:
    """Whether an eval record is of the seed as it stands: trained on since (a reopened stale stop
    interrupted before its new evaluation), its curve is longer than the epochs the record counts."""
    trained = record.get("epochs_trained")
    return trained is None or int(trained) == len(curve(run))


def _can_train_on(done: dict[str, Any], cfg: dict[str, Any]) -> bool:
    """Whether a finished seed has epochs left: it stopped at its epoch budget (not at its plateau, not by
    ``patience``) and the recipe's ``extra_epochs`` now allow more. They only add epochs after the
    schedule's end, so training on gives what a run with them from the start gives."""
    budget = epoch_budget(cfg)
    return done.get("stopped") == "epochs" and int(done.get("epochs_trained", budget)) < budget


def stale_plateau(run: Path, plateau: dict[str, Any] | None) -> bool:
    """Whether the seed stopped at a plateau that today's criterion does not see in its curve (a stop made
    by the curve-only criterion of earlier versions, at a dip): such a seed trains on from its last.pt,
    exactly as a run that never stopped there."""
    return plateau is not None and (run / PLATEAU_FILE).is_file() and plateau_epoch(run, plateau) is None


def at_plateau(run: Path, plateau: dict[str, Any] | None) -> bool:
    """Whether the seed stopped at a plateau today's criterion sees (not one being trained on after a
    stale stop, whose plateau.json is gone)."""
    return (run / PLATEAU_FILE).is_file() and not stale_plateau(run, plateau)


def _train_seed(
    run: Path,
    folder: Path,
    cfg: dict[str, Any],
    recorded: dict[str, Any],
    digest: str,
    plateau: dict[str, Any] | None,
    runtime: dict[str, Any],
    on_epoch: EpochCallback | None,
    name: str,
    seed: int,
) -> None:
    """Train one seed from scratch, or continue it from its last.pt."""
    report = None if on_epoch is None else (lambda done_, total, sec: on_epoch(name, seed, done_, total, sec))
    callbacks = _epoch_callbacks(run, plateau, report)
    if (run / "weights" / "last.pt").is_file():
        overrides = {**runtime, "verbose": False, "progress": False, "extra_epochs": int(cfg.get("extra_epochs", 0))}
        trainer = Trainer.resume(run, overrides, callbacks=callbacks)
    else:
        if _rank() == 0:
            write_json(run / "ablate.json", {"fingerprint": digest, "config": recorded})
        where = {"project": str(folder), "name": run.name, "exist_ok": True}
        trainer = Trainer({**cfg, **where, **runtime}, callbacks=callbacks)
    trainer.fit()


def training_record(run: Path, cfg: dict[str, Any]) -> dict[str, Any]:
    """How long a seed trained: epochs run, why it stopped (the plateau or the epoch budget: the schedule's
    ``epochs`` and the ``extra_epochs`` after it), wall-clock seconds and, where logged, CPU seconds."""
    stopped = read_json(run / PLATEAU_FILE)
    rows = results_rows(run)
    epochs = len(curve(run, rows))
    budget = epoch_budget(cfg)
    cpu = train_cpu_seconds(rows)
    return {
        "epochs_trained": epochs,
        "epochs_max": budget,
        "stopped": "plateau" if stopped is not None else ("epochs" if epochs >= budget else "early"),
        "train_s": round(train_seconds(rows), 1),
        **({"train_cpu_s": round(cpu, 1)} if cpu is not None else {}),
    }


def evaluate(
    run: Path, cfg: dict[str, Any], split: str, threads: int | None = None, protocol: str = "yolo"
) -> dict[str, Any]:
    """Validate the run's best.pt (last.pt without one) on ``split`` of the data it was trained on; the mAP
    columns follow ``protocol`` (``yolo`` or ``coco``; P, R and F1 are the YOLO convention's either way)."""
    from uadlib.data import YOLODataset, build_dataloader
    from uadlib.engine.data_setup import eval_dataset, trained_on
    from uadlib.engine.validator import validate
    from uadlib.models.checkpoint import model_from_checkpoint, read_checkpoint

    weights = run / "weights" / "best.pt"
    weights = weights if weights.is_file() else run / "weights" / "last.pt"
    ckpt = read_checkpoint(weights)
    model = model_from_checkpoint(ckpt, source=str(weights)).eval()
    data = eval_dataset(None, None, trained_on(ckpt))
    images = data.get(split)
    if not images:
        raise ValueError(f"{data['yaml_file']}: split {split!r} is empty or missing (recipe key 'split')")
    imgsz = int((ckpt.get("train_args") or {}).get("imgsz") or cfg["imgsz"])
    dataset = YOLODataset(
        images,
        imgsz=imgsz,
        task=model.task,
        augment=False,
        nc=None if data["single_cls"] else data["nc"],
        single_cls=data["single_cls"],
        name=split,
        verbose=False,
    )
    workers = min(int(cfg["workers"]), threads or 1)
    loader = build_dataloader(dataset, int(cfg["batch"]) * 2, workers=workers, shuffle=False)
    device = next(iter(model.parameters())).device
    res = validate(
        model,
        loader,
        names=data["names"],
        conf=cfg["conf"],
        iou=cfg["iou"],
        max_det=cfg["max_det"],
        device=device,
        verbose=False,
        single_cls=data["single_cls"],
        protocol="both" if protocol == "coco" else "yolo",
    )
    maps = res["coco"] if protocol == "coco" else res
    return {
        "P": float(res["mp"]),
        "R": float(res["mr"]),
        "F1": float(res["f1"]),
        "mAP50": float(maps["map50"]),
        "mAP50-95": float(maps["map50_95"]),
        "protocol": protocol,
        "weights": weights.name,
        "epoch": int(ckpt.get("epoch", -1)) + 1,
        "split": split,
        "images": len(dataset),
        "imgsz": imgsz,
    }


def profile_arm(recipe: Recipe, name: str, results: Path) -> dict[str, Any]:
    """Count and time the arm's trained model (the first seed's: every seed has the same architecture)."""
    from uadlib.models.checkpoint import model_from_checkpoint, read_checkpoint
    from uadlib.profile import measure_latency, profile

    run = arm_dir(results, name) / f"seed{recipe.seeds[0]}" / "weights"
    weights = run / "best.pt" if (run / "best.pt").is_file() else run / "last.pt"
    model = model_from_checkpoint(read_checkpoint(weights), source=str(weights)).cpu().eval()
    p = recipe.profile
    counts = profile(model, imgsz=p["gflops_imgsz"], latency=False)
    cpu_ms = measure_latency(model, p["latency_imgsz"], threads=p["threads"], runs=p["runs"], warmup=p["warmup"])
    record: dict[str, Any] = {
        "params": int(counts["params"]),
        "size_mb": float(counts["size_mb_fp16"]),
        "size_mb_fp32": float(counts["size_mb_fp32"]),
        "gflops": float(counts["gflops"]),
        "gflops_conv": float(counts["gflops_conv"]),
        "gflops_imgsz": p["gflops_imgsz"],
        "cpu_ms": float(cpu_ms),
        "cpu_fps": 1e3 / float(cpu_ms),
        "latency_imgsz": p["latency_imgsz"],
        "threads": p["threads"],
        "cpu": _cpu_name(),
    }
    if torch.cuda.is_available():
        gpu_ms = measure_latency(model.cuda(), p["latency_imgsz"], runs=p["runs"], warmup=p["warmup"])
        record.update(gpu_ms=float(gpu_ms), gpu_fps=1e3 / float(gpu_ms), gpu=torch.cuda.get_device_name())
    write_json(arm_dir(results, name) / "profile.json", record)
    return record


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()
