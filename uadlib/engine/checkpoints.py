"""Training checkpoints: what last.pt / best.pt hold and how a run is resumed from them.

A checkpoint is the plain dict of :func:`uadlib.models.checkpoint.checkpoint_dict` — ``model_yaml``,
``model`` (the EMA weights: what inference and validation use), ``names`` — plus ``epoch``,
``best_fitness``, ``metrics`` (the epoch's scalar metrics), ``train_args`` (the resolved config),
``dataset`` (the training data as evaluated: ``yaml``, ``data``, ``single_cls``, ``nc``, ``names``;
see :func:`uadlib.engine.data_setup.dataset_record`; ``uad-val`` defaults to it), ``provenance``
(:func:`run_provenance`: uadlib and torch versions, the git commit, the dataset by shipped name or by
path relative to the run folder; checkpoints written before it have none, and read the same) and
``train_state`` with everything an exact resume needs:

- ``model``: the raw (non-averaged) weights and buffers;
- ``optimizer``: the optimizer's state dict (momentum buffers, group settings);
- ``ema``: ``updates`` (the decay ramp position), ``decay``, ``tau``;
- ``scheduler``: ``epoch`` (the next epoch's schedule position), ``lrf``, ``cos_lr``;
- ``epoch``, ``best_fitness``, ``best_epoch``, ``guard`` (skipped-step counts);
- ``scaler``: the AMP grad scaler (CUDA runs), or None;
- ``rng``: per rank, the Python, numpy, torch (and CUDA) generator states;
- ``cfg``: the resolved config; ``world_size``.

Everything is tensors and plain data, so ``torch.load(path, weights_only=True)`` reads it.
"""

from __future__ import annotations

import os
import shutil
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uadlib.core.files import atomic_write
from uadlib.core.provenance import portable, provenance
from uadlib.models.checkpoint import atomic_save, read_checkpoint

# validator keys -> results.csv column names (after "metrics/")
SCALAR_METRICS = {
    "mp": "precision",
    "mr": "recall",
    "f1": "F1",
    "map50": "mAP50",
    "map50_95": "mAP50-95",
    "fitness": "fitness",
}


def scalar_metrics(metrics: Mapping[str, Any]) -> dict[str, float]:
    """The scalar metrics of a validation, under the validator's keys."""
    return {k: float(metrics[k]) for k in SCALAR_METRICS if k in metrics}


def atomic_copy(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Copy ``src`` to a temporary file beside ``dst``, then rename it over ``dst``; ``dst`` gets ``src``'s mode."""
    mode = stat.S_IMODE(os.stat(src).st_mode)
    by_fd = os.chmod in os.supports_fd
    with open(src, "rb") as fin, atomic_write(dst) as fout:
        shutil.copyfileobj(fin, fout)
        if by_fd:
            os.chmod(fout.fileno(), mode)  # before the rename: dst never shows other permissions
    if not by_fd:  # pragma: no cover - platforms without fchmod
        os.chmod(dst, mode)
    return Path(dst)


def find_last(run: str | os.PathLike) -> Path:
    """``RUN_DIR`` -> ``RUN_DIR/weights/last.pt`` (a path to a .pt file is taken as is)."""
    run = Path(run)
    path = run if run.suffix == ".pt" else run / "weights" / "last.pt"
    if not path.is_file():
        raise FileNotFoundError(f"cannot resume: {path} does not exist (expected a run directory or its last.pt)")
    return path


def read_resume(run: str | os.PathLike) -> tuple[dict, Path]:
    """The checkpoint to resume from and the run directory it belongs to.

    An unreadable checkpoint raises ValueError in one line naming the file, why, and a readable
    alternative in its folder when there is one (:func:`resumable_alternative`).
    """
    path = find_last(run)
    try:
        ckpt = read_checkpoint(path)
        if "train_state" not in ckpt:
            raise ValueError(f"{path}: has no train_state (not written by the trainer, or stripped)")
    except ValueError as e:
        why = load_error_text(e)
        alt = resumable_alternative(path)
        hint = (
            f"; {alt[0]} is intact (epoch {alt[1] + 1}): uad-train --resume {alt[0]}"
            if alt
            else "; no other readable checkpoint in its folder"
        )
        raise ValueError(f"cannot resume: {why}{hint}") from None
    run_dir = path.parent.parent if path.parent.name == "weights" else path.parent
    return ckpt, run_dir


def load_error_text(error: BaseException) -> str:
    """A load error in one line. :func:`uadlib.models.checkpoint.read_checkpoint` already keeps only the
    first sentence of torch's message and never its advice to load with ``weights_only=False``."""
    return (str(error).splitlines() or [type(error).__name__])[0]


def resumable_alternative(bad: str | os.PathLike) -> tuple[Path, int] | None:
    """A readable checkpoint with a training state beside ``bad``: the newest epoch among best.pt,
    last.pt and epochN.pt; ``(path, epoch)`` or None."""
    bad = Path(bad)
    found: list[tuple[int, Path]] = []
    for cand in sorted(bad.parent.glob("*.pt")):
        if cand.resolve() == bad.resolve():
            continue
        try:
            ckpt = read_checkpoint(cand)
        except (ValueError, FileNotFoundError):
            continue
        if "train_state" in ckpt:
            found.append((int(ckpt["train_state"]["epoch"]), cand))
    if not found:
        return None
    epoch, path = max(found, key=lambda t: (t[0], t[1].name == "last.pt", t[1].name == "best.pt"))
    return path, epoch


_RUN_PROVENANCE: dict[tuple[str, str], dict[str, Any]] = {}


def run_provenance(run_dir: str | os.PathLike, dataset: str | os.PathLike | None) -> dict[str, Any]:
    """The ``provenance`` record of a run's checkpoints (:func:`uadlib.core.provenance.provenance`).

    Taken once per run folder and process, at the run's first checkpoint: the git commit is the one the
    run started from even when the repository moves on while it trains (a resumed run records its own).
    """
    key = (str(Path(run_dir).resolve()), os.fspath(dataset) if dataset is not None else "")
    if key not in _RUN_PROVENANCE:
        _RUN_PROVENANCE[key] = provenance(dataset, run_dir)
    return dict(_RUN_PROVENANCE[key])


# the string entries of a checkpoint that may name files of the training machine
_PATH_KEYS = ("train_args", "dataset", "provenance")


def portable_checkpoint(
    ckpt: Mapping[str, Any], run_dir: str | os.PathLike | None = None, extra: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """A checkpoint dict ready to ship: the absolute paths of its ``train_args``, ``dataset`` and
    ``provenance`` rewritten (a shipped dataset YAML by its name, another path relative to ``run_dir``),
    ``provenance`` added when it has none (``extra`` entries added to it). The tensors are the same
    objects, not copies; ``train_state`` (which a resume needs with its real paths) is dropped."""
    out = {k: v for k, v in ckpt.items() if k != "train_state"}
    for key in _PATH_KEYS:
        if key in out:
            out[key] = portable(out[key], run_dir)
    if "provenance" not in out:
        dataset = out.get("dataset")
        record: Mapping[str, Any] = dataset if isinstance(dataset, Mapping) else {}
        out["provenance"] = portable(provenance(record.get("yaml") or record.get("data"), run_dir), run_dir)
    if extra:
        out["provenance"] = {**out["provenance"], **extra}
    return out


def ship_checkpoint(
    src: str | os.PathLike,
    dst: str | os.PathLike,
    half: bool = True,
    run_dir: str | os.PathLike | None = None,
    note: str | None = None,
) -> Path:
    """Write the release form of a checkpoint (what ``weights/`` holds): :func:`portable_checkpoint` of
    ``src``, float tensors in fp16 when ``half``, written atomically (``dst`` may be ``src``).

    ``run_dir`` defaults to the trainer's run folder of ``src`` (``RUN/weights/best.pt`` -> ``RUN``, where
    ``RUN/args.yaml`` exists); without one, absolute paths become bare file names. ``note`` is stored as
    ``provenance["note"]``.
    """
    src = Path(src)
    if run_dir is None and src.parent.name == "weights" and (src.parent.parent / "args.yaml").is_file():
        run_dir = src.parent.parent
    ckpt = portable_checkpoint(read_checkpoint(src), run_dir, {"note": note} if note else None)
    if half:
        ckpt["model"] = {k: v.half() if v.is_floating_point() else v for k, v in ckpt["model"].items()}
    return atomic_save(ckpt, dst)
