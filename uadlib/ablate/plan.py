"""From a recipe to what each arm trains: one training configuration per arm and seed, and where it goes.

The order of precedence is the trainer's defaults, the quiet run defaults of an ablation, the
recipe's base (``base`` file, then ``train``), the arm's ``overrides``, ``--quick``, the seed. So
every arm sees the same data, epochs, image size and hyperparameters unless it names a key itself.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uadlib.ablate.recipe import RUN_DEFAULTS, Arm, Recipe, RecipeError, parse_seeds, split_keys
from uadlib.engine.config import RESUME_OVERRIDABLE, TrainConfigError, parse_overrides, resolve_config
from uadlib.models.builder import ConfigError
from uadlib.models.zoo import resolve_config as resolve_model

# keys that say where and how a run goes, not what it computes: left out of an arm's fingerprint
RUN_KEYS = (*RESUME_OVERRIDABLE, "project", "name", "exist_ok")


@dataclass(frozen=True)
class Settings:
    """How a recipe is run: ``quick`` (few epochs, small images, the first seed), ``paper_data`` (the
    paper's dataset with ``paper_train``), ``overrides`` (training keys set for every arm, ``--set``),
    ``seeds`` (the seeds trained instead of the recipe's, ``--seeds``; None keeps the recipe's)."""

    quick: bool = False
    paper_data: bool = False
    overrides: tuple[tuple[str, Any], ...] = ()
    seeds: tuple[int, ...] | None = None

    @property
    def suffix(self) -> str:
        """What the default results folder name gets, so that each way of running has its own folder."""
        text = ("-quick" if self.quick else "") + ("-paper" if self.paper_data else "")
        for key, value in self.overrides:
            text += "-" + re.sub(r"[^A-Za-z0-9.+]", "", f"{key}{value}")
        if self.seeds is not None:
            text += (
                f"-seeds{len(self.seeds)}"
                if self.seeds == tuple(range(len(self.seeds)))
                else "-seeds" + ".".join(map(str, self.seeds))
            )
        return text


def apply_settings(recipe: Recipe, settings: Settings) -> Recipe:
    """The recipe as these settings run it (``--seeds`` replaces its seeds; ``--quick`` trains the first only)."""
    seeds = settings.seeds if settings.seeds is not None else recipe.seeds
    return dataclasses.replace(recipe, seeds=seeds[:1] if settings.quick else seeds)


def make_settings(
    recipe: Recipe, quick: bool = False, paper_data: bool = False, overrides: Any = None, seeds: Any = None
) -> Settings:
    """Settings with ``overrides`` (a mapping or ``key=value`` texts) checked as training keys of the recipe.

    ``seeds``: a count, a list of seeds or their text (``3``, ``0,4,7``), instead of the recipe's.
    """
    if overrides is not None and not isinstance(overrides, Mapping):
        try:
            overrides = parse_overrides(overrides)
        except TrainConfigError as e:
            raise RecipeError(f"--set: {e}") from None
    train, model = split_keys(dict(overrides or {}), "--set")
    if model:
        raise RecipeError(f"--set: key {next(iter(model))!r} is a model key; put it in the recipe's arms")
    return Settings(quick=quick, paper_data=paper_data, overrides=tuple(train.items()), seeds=_seeds(seeds))


def _seeds(v: Any) -> tuple[int, ...] | None:
    if v is None:
        return None
    if isinstance(v, str):
        try:
            parts = [int(p) for p in v.split(",")]
        except ValueError:
            raise RecipeError(f"--seeds: expected a count or comma-separated seeds (3, or 0,4,7), got {v!r}") from None
        v = parts[0] if len(parts) == 1 else parts
    return parse_seeds(list(v) if isinstance(v, tuple) else v, "--seeds")


def results_dir(
    recipe: Recipe, settings: Settings, project: str | os.PathLike = "runs/ablate", name: str | None = None
) -> Path:
    """``project/NAME`` where NAME is the recipe's name with ``-quick`` / ``-paper`` (one folder per way of running)."""
    return Path(project) / (name or f"{recipe.name}{settings.suffix}")


def arm_model(recipe: Recipe, arm: Arm, base_model: Any) -> Any:
    """The arm's model: a zoo name or path as given, or the resolved YAML mapping when model keys change it.

    ``activation: null`` removes the YAML's activation (the library default, SiLU, applies).
    """
    edits = {**recipe.model_overrides, **arm.model_overrides}
    model = arm.model if arm.model is not None else base_model
    if not edits:
        return model
    try:
        cfg, _ = resolve_model(model)
    except ConfigError as e:
        raise RecipeError(f"{recipe.source or recipe.name}: arm {arm.name!r}: {e}") from None
    for key, value in edits.items():
        if value is None:
            cfg.pop(key, None)
        else:
            cfg[key] = value
    return cfg


def arm_config(recipe: Recipe, arm: Arm, seed: int, settings: Settings) -> dict[str, Any]:
    """The full training configuration of one arm and seed (the run keys are the runner's)."""
    cfg: dict[str, Any] = {**RUN_DEFAULTS, **recipe.train, **arm.overrides}
    if settings.paper_data:
        if recipe.paper_data is None:
            raise RecipeError(f"{recipe.source or recipe.name}: --paper-data: the recipe names no 'paper_data'")
        cfg["data"] = recipe.paper_data
        cfg.update(recipe.paper_train)
    if settings.quick:
        cfg.update(recipe.quick)
    cfg.update(dict(settings.overrides))
    cfg["seed"] = int(seed)
    try:
        cfg = resolve_config(cfg)
    except TrainConfigError as e:
        raise RecipeError(f"{recipe.source or recipe.name}: arm {arm.name!r}: {e}") from None
    cfg["model"] = arm_model(recipe, arm, cfg["model"])
    return cfg


def fingerprint(cfg: Mapping[str, Any]) -> str:
    """A digest of what a run computes (every key but the run keys): equal digests, interchangeable results."""
    kept = {k: cfg[k] for k in sorted(cfg) if k not in RUN_KEYS}
    text = json.dumps(kept, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """The keys (not run keys) whose values differ, as ``key: old -> new`` texts."""
    keys = sorted((set(old) | set(new)) - set(RUN_KEYS))
    return [f"{k}: {old.get(k)!r} -> {new.get(k)!r}" for k in keys if old.get(k) != new.get(k)]
