"""Ablation recipes: one YAML names a base training setup, the arms that differ from it, and the table.

Every arm is trained with the same base configuration; an arm changes only its model and the keys
it lists under ``overrides``. Training keys are those of ``uad-train`` (:mod:`uadlib.engine.config`);
the model keys of :data:`MODEL_KEYS` (``activation``, ``scale`` ...) edit the arm's model YAML
instead, so ``activation: gelu`` swaps the activation of one arm without a new config file.
Errors are :class:`RecipeError`, one line naming the file and the key. See docs/ablate.md.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import yaml

from uadlib.core.resources import local_or_shipped, shipped_hint
from uadlib.engine.config import DEFAULTS, STR_KEYS, TrainConfigError, check_config, read_config_file, suggest

# keys of a model YAML an arm (or the recipe's `train`) may set: they edit the model, not the trainer
MODEL_KEYS = ("activation", "scale", "scales", "depth_multiple", "width_multiple")
# table columns: id -> heading (the table always starts with the arm and ends with seeds and status)
COLUMNS = {
    "P": "P (%)",
    "R": "R (%)",
    "F1": "F1",
    "mAP50": "mAP50 (%)",
    "mAP50-95": "mAP50-95 (%)",
    "params": "Params (M)",
    "size_mb": "Size (MB, fp16)",
    "gflops": "GFLOPs (all ops)",
    "gflops_conv": "GFLOPs (conv/linear, papers')",
    "cpu_ms": "CPU latency (ms)",
    "cpu_fps": "CPU FPS",
    "gpu_fps": "GPU FPS",
    "epochs": "Epochs (mean/seed)",
    "train_min": "Train time (min/seed)",
    "train_cpu_min": "Train CPU time (min/seed)",
    "train_loss": "Train loss (last epochs)",
    "vs_prev": "ΔmAP50 vs row above (Welch p)",
    "vs_first": "ΔmAP50 vs first row (Welch p)",
}
PROFILE_DEFAULTS = {"gflops_imgsz": 640, "latency_imgsz": 640, "threads": 1, "runs": 20, "warmup": 3}
QUICK_DEFAULTS = {"epochs": 2, "imgsz": 128}
# what an ablation changes in the trainer's own defaults: arms are trained quietly, the runner reports
RUN_DEFAULTS = {"verbose": False, "progress": False, "plots": False}
TOP_KEYS = (
    "name",
    "title",
    "paper",
    "base",
    "train",
    "arms",
    "seeds",
    "columns",
    "profile",
    "quick",
    "paper_data",
    "paper_train",
    "split",
    "protocol",
    "slurm",
    "plateau",
)
# the plateau stop's defaults: window of epochs, tolerance on the metric's fraction (0.01 = 1 point)
PLATEAU_DEFAULTS = {"window": 5, "tolerance": 0.01, "metric": "mAP50"}
PLATEAU_METRICS = ("mAP50", "mAP50-95")
ARM_KEYS = ("name", "model", "overrides", "paper", "note")
_NAME = re.compile(r"^[A-Za-z0-9_+][A-Za-z0-9._+-]*$")


class RecipeError(ValueError):
    """A recipe that cannot be used; the message is one line naming the file and the key."""


@dataclass(frozen=True)
class Arm:
    """One row of the table: a model and the keys it changes (training keys and model keys apart)."""

    name: str
    model: str | dict | None  # None: the base configuration's model
    overrides: dict[str, Any] = field(default_factory=dict)
    model_overrides: dict[str, Any] = field(default_factory=dict)
    paper: dict[str, Any] = field(default_factory=dict)
    note: str = ""


@dataclass(frozen=True)
class Recipe:
    """A parsed recipe (see :func:`read_recipe`); ``source`` is how to name it again (path or shipped name)."""

    name: str
    title: str
    arms: tuple[Arm, ...]
    train: dict[str, Any]  # the base training keys (the `base` recipe file under the `train` mapping)
    model_overrides: dict[str, Any]  # model keys of the `train` mapping (every arm)
    seeds: tuple[int, ...] = (0,)
    columns: tuple[str, ...] = tuple(COLUMNS)
    profile: dict[str, int] = field(default_factory=lambda: dict(PROFILE_DEFAULTS))
    quick: dict[str, Any] = field(default_factory=lambda: dict(QUICK_DEFAULTS))
    paper_data: str | None = None
    paper_train: dict[str, Any] = field(default_factory=dict)  # training keys that go with --paper-data
    split: str = "val"
    protocol: str = "yolo"  # the mAP columns: the YOLO convention or the COCO protocol (docs/metrics.md)
    slurm: dict[str, Any] = field(default_factory=dict)
    plateau: dict[str, Any] | None = None  # stop an arm-seed once its curve is flat (see PLATEAU_DEFAULTS)
    paper: str = ""
    source: str | None = None
    raw: dict[str, Any] = field(default_factory=dict)

    def arm(self, name: str) -> Arm:
        for a in self.arms:
            if a.name == name:
                return a
        names = [a.name for a in self.arms]
        raise RecipeError(
            f"{self.source or self.name}: no arm {name!r}{suggest(name, names)} (arms: {', '.join(names)})"
        )


def locate(recipe: str | os.PathLike) -> Path | Traversable:
    """A recipe file, or the name of one shipped in ``recipes/ablate`` (``paper000-table3.yaml`` or without .yaml)."""
    found = local_or_shipped("ablate", recipe)
    if found is None:
        hint = shipped_hint("ablate", recipe, "recipes")
        raise RecipeError(f"ablation recipe {recipe} is neither a file nor a shipped recipe; {hint}")
    return found


def read_recipe(recipe: str | os.PathLike) -> Recipe:
    """Read and check an ablation recipe (a file, or a shipped recipe's name)."""
    source = locate(recipe)
    where = str(source)
    try:
        data = yaml.safe_load(source.read_text(encoding="utf-8"))
    except yaml.YAMLError as e:
        raise RecipeError(f"{where}: not valid YAML: {' '.join(str(e).split())}") from None
    except UnicodeDecodeError:
        raise RecipeError(f"{where}: not a YAML text file (not UTF-8)") from None
    # a shipped recipe is named again by its name (it resolves anywhere) and names no files beside it;
    # an installed one may be a plain Path too, so tell them apart by what was asked for
    local = Path(recipe).expanduser().is_file()
    folder = Path(str(source)).parent if local else None
    label = str(Path(recipe).expanduser().resolve()) if local else Path(str(recipe)).name
    return parse_recipe(data, where=where, folder=folder, source=label, default_name=Path(str(source)).stem)


def parse_recipe(
    data: Any,
    where: str = "recipe",
    folder: Path | None = None,
    source: str | None = None,
    default_name: str = "ablation",
) -> Recipe:
    """Check a recipe mapping (as read from YAML); ``where`` names it in errors, ``folder`` resolves its paths."""
    if not isinstance(data, dict) or not data:
        raise RecipeError(f"{where}: expected a mapping with at least 'arms' at the top level")
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise RecipeError(f"{where}: unknown key {unknown[0]!r}{suggest(unknown[0], TOP_KEYS)}")
    name = _text(data.get("name", default_name), where, "name")
    if not _NAME.match(name):
        raise RecipeError(f"{where}: key 'name': {name!r} is not a folder name (letters, digits, . _ + -)")
    train, model_keys = _train(data, where, folder)
    arms = _arms(data.get("arms"), where, folder)
    return Recipe(
        name=name,
        title=_text(data.get("title", name), where, "title"),
        paper=_text(data.get("paper", ""), where, "paper"),
        arms=arms,
        train=train,
        model_overrides=model_keys,
        seeds=parse_seeds(data.get("seeds", [0]), where),
        columns=_columns(data.get("columns"), where),
        profile=_profile(data.get("profile"), where),
        quick=_quick(data.get("quick"), where),
        paper_data=_optional_text(data.get("paper_data"), where, "paper_data"),
        paper_train=_training_only(data.get("paper_train"), where, "paper_train"),
        split=_split(data.get("split", "val"), where),
        protocol=_protocol(data.get("protocol", "yolo"), where),
        slurm=_mapping(data.get("slurm"), where, "slurm"),
        plateau=_plateau(data.get("plateau"), where),
        source=source,
        raw=data,
    )


def _text(v: Any, where: str, key: str) -> str:
    if not isinstance(v, (str, int, float)) or isinstance(v, bool):
        raise RecipeError(f"{where}: key {key!r}: expected a string, got {v!r}")
    return str(v)


def _optional_text(v: Any, where: str, key: str) -> str | None:
    return None if v is None else _text(v, where, key)


def _mapping(v: Any, where: str, key: str) -> dict[str, Any]:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise RecipeError(f"{where}: key {key!r}: expected a mapping, got {v!r}")
    return dict(v)


def split_keys(mapping: Mapping[str, Any], where: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Training keys and model keys of a mapping, each checked (unknown keys name the closest known one)."""
    model = {k: v for k, v in mapping.items() if k in MODEL_KEYS}
    train = {k: _number(v) if k not in STR_KEYS else v for k, v in mapping.items() if k not in MODEL_KEYS}
    for k in train:
        if k not in DEFAULTS:
            raise RecipeError(f"{where}: unknown key {k!r}{suggest(k, (*DEFAULTS, *MODEL_KEYS))}")
    try:
        check_config(train, where)
    except TrainConfigError as e:
        raise RecipeError(str(e)) from None
    return train, model


def _number(v: Any) -> Any:
    """PyYAML reads ``1e-3`` (no dot) as a string; take such numbers as numbers."""
    if isinstance(v, str):
        for cast in (int, float):
            try:
                return cast(v)
            except ValueError:
                pass
    return v


def _train(data: dict, where: str, folder: Path | None) -> tuple[dict[str, Any], dict[str, Any]]:
    base: dict[str, Any] = {}
    if data.get("base") is not None:
        ref = _text(data["base"], where, "base")
        path = folder / ref if folder is not None and (folder / ref).is_file() else ref
        try:
            base = read_config_file(path)
        except TrainConfigError as e:
            raise RecipeError(f"{where}: key 'base': {e}") from None
    train, model = split_keys(_mapping(data.get("train"), where, "train"), f"{where}: train")
    return _relative({**base, **train}, folder), model


def _relative(cfg: dict[str, Any], folder: Path | None) -> dict[str, Any]:
    """Paths that do not exist from the working directory are tried from the recipe's folder."""
    out = dict(cfg)
    for key in ("data", "weights", "model"):
        v = out.get(key)
        if folder is not None and isinstance(v, str) and not Path(v).expanduser().is_absolute():
            if not Path(v).exists() and (folder / v).exists():
                out[key] = str((folder / v).resolve())
    return out


def _arms(arms: Any, where: str, folder: Path | None) -> tuple[Arm, ...]:
    if not isinstance(arms, list) or not arms:
        raise RecipeError(f"{where}: key 'arms': expected a non-empty list of arms")
    out: list[Arm] = []
    for i, a in enumerate(arms):
        at = f"{where}: arms[{i}]"
        if not isinstance(a, dict):
            raise RecipeError(f"{at}: expected a mapping with 'name', got {a!r}")
        bad = [k for k in a if k not in ARM_KEYS]
        if bad:
            raise RecipeError(f"{at}: unknown key {bad[0]!r}{suggest(bad[0], ARM_KEYS)}")
        if "name" not in a:
            raise RecipeError(f"{at}: key 'name' is missing")
        name = _text(a["name"], at, "name")
        if not _NAME.match(name):
            raise RecipeError(f"{at}: key 'name': {name!r} is not a folder name (letters, digits, . _ + -)")
        if name in {x.name for x in out}:
            raise RecipeError(f"{at}: key 'name': {name!r} is used twice")
        at = f"{at} ({name})"
        model = a.get("model")
        if model is not None and not isinstance(model, (str, dict)):
            raise RecipeError(f"{at}: key 'model': expected a zoo name, a YAML path or a mapping, got {model!r}")
        if isinstance(model, str):
            model = _relative({"model": model}, folder)["model"]
        train, model_keys = split_keys(_mapping(a.get("overrides"), at, "overrides"), f"{at}: overrides")
        paper = _mapping(a.get("paper"), at, "paper")
        out.append(Arm(name, model, train, model_keys, paper, _text(a.get("note", ""), at, "note")))
    return tuple(out)


def parse_seeds(v: Any, where: str) -> tuple[int, ...]:
    """A seed count (``3``: seeds 0, 1, 2) or a list of distinct seeds, as the recipe key ``seeds`` takes."""
    if isinstance(v, int) and not isinstance(v, bool):
        if v < 1:
            raise RecipeError(f"{where}: key 'seeds': expected a count >= 1 or a list of seeds, got {v}")
        return tuple(range(v))
    ok = isinstance(v, list) and v and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in v)
    if not ok or len(set(v)) != len(v):
        raise RecipeError(f"{where}: key 'seeds': expected a count or a list of distinct integers >= 0, got {v!r}")
    return tuple(v)


def _columns(v: Any, where: str) -> tuple[str, ...]:
    if v is None:
        return tuple(COLUMNS)
    if not isinstance(v, list) or not v:
        raise RecipeError(f"{where}: key 'columns': expected a list of {', '.join(COLUMNS)}")
    for c in v:
        if c not in COLUMNS:
            raise RecipeError(f"{where}: key 'columns': unknown column {c!r}{suggest(str(c), COLUMNS)}")
    return tuple(v)


def _profile(v: Any, where: str) -> dict[str, int]:
    given = _mapping(v, where, "profile")
    out = dict(PROFILE_DEFAULTS)
    for k, x in given.items():
        if k not in PROFILE_DEFAULTS:
            raise RecipeError(f"{where}: key 'profile': unknown key {k!r}{suggest(k, PROFILE_DEFAULTS)}")
        least = 0 if k == "warmup" else 1
        if not isinstance(x, int) or isinstance(x, bool) or x < least:
            raise RecipeError(f"{where}: key 'profile.{k}': expected an integer >= {least}, got {x!r}")
        out[k] = x
    return out


def _training_only(v: Any, where: str, key: str) -> dict[str, Any]:
    train, model = split_keys(_mapping(v, where, key), f"{where}: {key}")
    if model:
        raise RecipeError(f"{where}: {key}: key {next(iter(model))!r}: only training keys may be set here")
    return train


def _quick(v: Any, where: str) -> dict[str, Any]:
    return {**QUICK_DEFAULTS, **_training_only(v, where, "quick")}


def _protocol(v: Any, where: str) -> str:
    if v not in ("yolo", "coco"):
        raise RecipeError(f"{where}: key 'protocol': expected yolo or coco, got {v!r}")
    return v


def _split(v: Any, where: str) -> str:
    if v not in ("train", "val", "test"):
        raise RecipeError(f"{where}: key 'split': expected train, val or test, got {v!r}")
    return str(v)


def _plateau(v: Any, where: str) -> dict[str, Any] | None:
    """``plateau: 5`` (the window) or ``plateau: {window: 5, tolerance: 0.01, metric: mAP50, min_epochs: 60}``;
    None: off. ``min_epochs`` is kept only when given, so recipes without it keep their fingerprints."""
    if v is None or v is False:
        return None
    given = {"window": v} if isinstance(v, int) and not isinstance(v, bool) else _mapping(v, where, "plateau")
    out = dict(PLATEAU_DEFAULTS)
    known = [*PLATEAU_DEFAULTS, "min_epochs"]
    for k, x in given.items():
        if k not in known:
            raise RecipeError(f"{where}: key 'plateau': unknown key {k!r}{suggest(k, known)}")
        out[k] = _number(x)
    least = out.get("min_epochs", 0)
    if not isinstance(least, int) or isinstance(least, bool) or least < 0:
        raise RecipeError(f"{where}: key 'plateau.min_epochs': expected an integer >= 0, got {least!r}")
    w, tol, metric = out["window"], out["tolerance"], out["metric"]
    if not isinstance(w, int) or isinstance(w, bool) or w < 1:
        raise RecipeError(f"{where}: key 'plateau.window': expected an integer >= 1, got {w!r}")
    if not isinstance(tol, (int, float)) or isinstance(tol, bool) or not 0 <= tol < 1:
        raise RecipeError(
            f"{where}: key 'plateau.tolerance': expected a fraction in [0, 1) (0.01 = 1 point), got {tol!r}"
        )
    if metric not in PLATEAU_METRICS:
        choices = ", ".join(PLATEAU_METRICS)
        raise RecipeError(f"{where}: key 'plateau.metric': expected one of {choices}, got {metric!r}")
    return {
        "window": w,
        "tolerance": float(tol),
        "metric": metric,
        **({"min_epochs": least} if "min_epochs" in out else {}),
    }
