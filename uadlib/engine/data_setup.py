"""From the config's ``data`` key to training and validation loaders (rank-aware), and the data a
checkpoint is evaluated on."""

from __future__ import annotations

import difflib
import os
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import DataLoader

from uadlib.core.compat import no_instances_note
from uadlib.core.provenance import located
from uadlib.core.resources import shipped_file, shipped_names
from uadlib.data import YOLODataset, build_dataloader, load_dataset_yaml, synth
from uadlib.data.augment.defaults import DEFAULT_AUG
from uadlib.engine.distributed import DistContext, main_first
from uadlib.engine.sampling import EpochSampler, SeededDataset

SINGLE_CLASS_NAME = "obstacle"


def locate_data(data: str | None) -> Path | None:
    """A dataset YAML path, or the name of a shipped dataset YAML (``configs/data/``: ``synth-uad.yaml``,
    ``uad``), found through :mod:`importlib.resources`; None: the default set."""
    if data is None:
        return None
    path = Path(os.path.expanduser(str(data)))
    if path.is_file():
        return path
    shipped = shipped_file("data", path.name) if path.parent == Path(".") else None
    if shipped is not None:
        return Path(str(shipped))
    known = shipped_names("data")
    close = difflib.get_close_matches(path.name, known, n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else f"; configs/data has {', '.join(known) or 'nothing'}"
    raise FileNotFoundError(f"key 'data': {data!r} is neither a dataset YAML file nor a name in configs/data{hint}")


def load_data(data: str | None) -> dict[str, Any]:
    """The dataset YAML ``data`` names (see :func:`locate_data`), loaded; None: the default synthetic UAD set."""
    path = locate_data(data)
    if path is None:
        path = synth.default_dataset("uad")  # generated on first use
    return load_dataset_yaml(path)


def apply_single_cls(d: dict[str, Any], single_cls: bool) -> dict[str, Any]:
    """Set ``single_cls`` on a loaded dataset; with it, every class is one (named ``obstacle``)."""
    if single_cls and len(d["names"]) != 1:
        d["names"] = [SINGLE_CLASS_NAME]
    d["single_cls"] = bool(single_cls)
    d["nc"] = len(d["names"])
    return d


def resolve_dataset(cfg: Mapping[str, Any], ctx: DistContext) -> dict[str, Any]:
    """Load the dataset YAML (generating a synthetic set on rank 0 first); ``data: null`` -> synthetic UAD."""
    d = main_first(ctx, lambda: load_data(cfg["data"]))
    apply_single_cls(d, bool(cfg["single_cls"] or d.get("single_cls", False)))
    if d.get("train") is None:
        raise ValueError(f"{d['yaml_file']}: no 'train' split to train on")
    return d


def dataset_record(d: Mapping[str, Any], data: str | None) -> dict[str, Any]:
    """What a checkpoint keeps of its training data (key ``dataset``): enough to evaluate it on the same.

    ``yaml``: the resolved dataset YAML; ``data``: the config's ``data`` value as given (a name in
    configs/data/, a path, or None for the synthetic default), the fallback where ``yaml`` is gone;
    ``single_cls``; ``nc`` and ``names``: the classes the model was trained on.
    """
    return {
        "yaml": str(d["yaml_file"]),
        "data": data,
        "single_cls": bool(d["single_cls"]),
        "nc": int(d["nc"]),
        "names": list(d["names"]),
    }


def trained_on(ckpt: Mapping[str, Any]) -> dict[str, Any]:
    """A checkpoint's ``dataset`` record; for checkpoints written before it existed, what its
    ``train_args`` say (``data`` and ``single_cls`` as configured); {} without either."""
    rec = ckpt.get("dataset")
    if isinstance(rec, Mapping):
        return dict(rec)
    args = ckpt.get("train_args")
    if isinstance(args, Mapping) and "data" in args:
        return {"data": args.get("data"), "single_cls": bool(args.get("single_cls", False))}
    return {}


def eval_dataset(
    data: str | None = None,
    single_cls: bool | None = None,
    trained: Mapping[str, Any] | None = None,
    base: str | os.PathLike | None = None,
) -> dict[str, Any]:
    """The dataset to evaluate a model on: explicit ``data`` / ``single_cls`` first, else what the
    model was trained on (``trained``: a checkpoint's ``dataset`` record, whose relative paths are read
    from the working directory, else from ``base``: the model file's run folder), else the synthetic UAD
    set with every class kept.
    """
    trained = trained or {}
    if data is None and trained:
        named = trained.get("data")
        data = located(trained.get("yaml"), base) or located(named, base) or named
    d = load_data(data)
    if single_cls is None:
        single_cls = bool(trained.get("single_cls", False) or d.get("single_cls", False))
    return apply_single_cls(d, single_cls)


def augmentation(cfg: Mapping[str, Any]) -> dict[str, float]:
    return {k: cfg[k] for k in DEFAULT_AUG}


def build_train_loader(
    d: Mapping[str, Any], cfg: Mapping[str, Any], ctx: DistContext, task: str, batch_per_rank: int, workers: int
) -> tuple[YOLODataset, EpochSampler, DataLoader]:
    """The augmented training set, its epoch-seeded sampler (sharded over ranks) and its loader."""

    def make() -> YOLODataset:  # rank 0 first: it writes the label cache the others then read
        return YOLODataset(
            d["train"],
            imgsz=cfg["imgsz"],
            task=task,
            augment=True,
            hyp=augmentation(cfg),
            nc=None if d["single_cls"] else d["nc"],
            single_cls=d["single_cls"],
            cache_images=cfg["cache_images"],
            seed=cfg["seed"],
            name="train",
            verbose=ctx.main,
        )

    dataset = main_first(ctx, make)
    seeded = SeededDataset(dataset, seed=cfg["seed"])
    sampler = EpochSampler(seeded, num_replicas=ctx.world_size, rank=ctx.rank, shuffle=True, seed=cfg["seed"])
    loader = build_dataloader(seeded, batch_per_rank, workers=workers, sampler=sampler, seed=cfg["seed"])
    return dataset, sampler, loader


def build_val_loader(
    d: Mapping[str, Any], cfg: Mapping[str, Any], task: str, batch: int, workers: int
) -> DataLoader | None:
    """Letterboxed, unshuffled validation batches (rank 0); None without a ``val`` split."""
    if not d.get("val"):
        warnings.warn(
            f"{d['yaml_file']}: no 'val' split; validation is skipped and best.pt follows the training loss",
            stacklevel=2,
        )
        return None
    dataset = YOLODataset(
        d["val"],
        imgsz=cfg["imgsz"],
        task=task,
        augment=False,
        rect=False,
        nc=None if d["single_cls"] else d["nc"],
        single_cls=d["single_cls"],
        seed=cfg["seed"],
        name="val",
        verbose=True,
    )
    if not any(len(lab["cls"]) for lab in dataset.labels):  # every mAP would be 0 and say nothing
        warnings.warn(no_instances_note(str(d["yaml_file"]), "val", len(dataset)), stacklevel=2)
    return build_dataloader(dataset, batch, workers=workers, shuffle=False, seed=cfg["seed"])


def worker_count(requested: int, ctx: DistContext, batch_per_rank: int) -> int:
    """Workers per rank: as requested, but no more than this rank's share of CPUs or its batch size."""
    cpus = max(1, (os.cpu_count() or 1) // ctx.world_size)
    return max(0, min(int(requested), cpus, batch_per_rank))


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform tells it, else the CPU count)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - no sched_getaffinity (macOS, Windows)
        return os.cpu_count() or 1


def thread_count(
    requested: int | None,
    world_size: int = 1,
    cores: int | None = None,
    load: float | None = None,
    current: int | None = None,
) -> tuple[int, str]:
    """Intra-op threads for a training process and why: ``(n, reason)``.

    ``requested`` (the ``threads`` key) wins; automatic (None): this rank's share of the usable
    cores, less the cores other processes keep busy (``load``, default :func:`busy_elsewhere`),
    never above ``current`` (torch's own setting, which ``OMP_NUM_THREADS`` fixes), at least 1.
    """
    if requested is not None:
        return max(1, int(requested)), "threads key"
    cores = usable_cores() if cores is None else cores
    current = torch.get_num_threads() if current is None else current
    share = max(1, cores // max(1, world_size))
    if min(share, current) <= 1:  # one thread whatever the load: skip the quarter second of measuring it
        return 1, f"automatic: {cores} usable cores, world size {world_size}, torch set to {current} thread(s)"
    if load is None:
        load = busy_elsewhere()
    idle = max(1, cores - int(round(load)))
    n = max(1, min(share, idle, current))
    return n, f"automatic: {cores} usable cores, {load:.1f} busy elsewhere, world size {world_size}"


def busy_elsewhere(interval: float = 0.25) -> float:
    """How many of this process's usable cores other processes keep busy now.

    Measured over ``interval`` seconds from ``/proc/stat`` (the busy time of the cores in this
    process's affinity set, less this process's own CPU time), so that neither another machine
    tenant's cores nor the work this process itself finished a moment ago count: the 1-minute load
    average, which counts both, is only the fallback where ``/proc/stat`` is missing.
    """
    cpus = _affinity()
    before, own0, t0 = _cpu_times(cpus), time.process_time(), time.monotonic()
    if before is None:
        try:
            return float(os.getloadavg()[0])
        except (AttributeError, OSError):  # pragma: no cover - no load average (Windows)
            return 0.0
    time.sleep(interval)
    after, own = _cpu_times(cpus), (time.process_time() - own0) / max(time.monotonic() - t0, 1e-6)
    if after is None:  # pragma: no cover - /proc/stat vanished between two reads
        return 0.0
    busy = sum(
        (b1 - b0) / max(1, t1 - t0_) for (b0, t0_), (b1, t1) in zip(before, after, strict=True)
    )  # cores' worth of busy time on the usable cores
    return max(0.0, busy - own)


def _affinity() -> set[int] | None:
    try:
        return set(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - no sched_getaffinity (macOS, Windows)
        return None


def _cpu_times(cpus: set[int] | None, stat: str = "/proc/stat") -> list[tuple[int, int]] | None:
    """``(busy, total)`` clock ticks since boot of each core in ``cpus`` (None: all), from /proc/stat."""
    try:
        with open(stat, encoding="ascii") as f:
            lines = [ln.split() for ln in f if ln.startswith("cpu") and ln[3:4].isdigit()]
    except OSError:
        return None
    out = []
    for fields in lines:
        if cpus is not None and int(fields[0][3:]) not in cpus:
            continue
        ticks = [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal (guest is in user)
        total = sum(ticks)
        out.append((total - ticks[3] - ticks[4], total))
    return out or None
