"""The configuration of action-decision training (``uad-track-train``): one flat mapping with defaults.

Paper 001 gives the supervised stage's learning rate (1e-2, decayed by 1e-4 per epoch), the
REINFORCE stage's (1e-4), 250 jittered boxes per frame and the Eq. 1 threshold (0.7). The defaults
keep the REINFORCE rate, the per-epoch decay and the thresholds; the supervised stage uses Adam at
1e-3, because without the pretrained VGG-M layers SGD at 1e-2 barely moves in a CPU budget (see
``docs/tracking-adnet.md``), and the amounts shrink (epochs, batches, episodes, patch size) to what
one CPU thread trains in minutes; a recipe (``recipes/adnet-pursuit.yaml``) or flags change them.
"""

from __future__ import annotations

import difflib
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml


class ActionTrainConfigError(ValueError):
    """A configuration that cannot be used; the message names the key (and the file)."""


@dataclass(frozen=True)
class ActionTrainConfig:
    seed: int = 0
    net: dict = field(default_factory=dict)  # ActionNetConfig overrides (patch_size, channels, fc, ...)
    alpha: float = 0.03  # ADNet's step size, relative to the box
    context: float = 1.5  # the patch covers the box enlarged by this factor
    # data: generated pursuit sequences (uadlib.worlds.pursuit) or a folder written by write_sequences
    data: str | None = None
    eval_data: str | None = None
    sequences: int = 6
    sequence_frames: int = 150
    sequence_seed: int = 0
    image_size: tuple[int, int] = (640, 480)
    eval_sequences: int = 2
    eval_seed: int = 1000
    # stage 1: supervised pre-training on Gaussian-jittered boxes, Eq. 2 labels
    epochs: int = 10
    batches: int = 40
    batch_frames: int = 8
    per_frame: int = 16
    jitter_xy: float = 0.3
    jitter_scale: float = 0.2
    jitter_aspect: float = 0.1
    optimizer: str = "adam"  # from scratch, Adam learns in the budget where SGD at the paper's 1e-2 barely moves
    lr: float = 1e-3
    lr_decay: float = 1e-4  # lr / (1 + lr_decay * epoch)
    momentum: float = 0.9
    weight_decay: float = 5e-4
    conf_weight: float = 1.0
    colour_aug: bool = True  # channel order and gains drawn per frame (both stages)
    # stage 2: REINFORCE (Eq. 3) with the Eq. 1 reward
    episodes: int = 1600
    rl_frames: int = 4
    rl_per_frame: int = 8
    rl_lr: float = 1e-4
    rl_jitter_xy: float = 0.15
    rl_jitter_scale: float = 0.1
    rl_jitter_aspect: float = 0.05
    max_actions: int = 20
    reward_iou: float = 0.7
    baseline: bool = False  # subtract the batch's mean reward (not in Eq. 3; off by default)
    export: bool = True

    def to_dict(self) -> dict:
        d = asdict(self)
        d["image_size"] = list(self.image_size)
        return d


_POSITIVE_INT = {
    "sequences",
    "sequence_frames",
    "epochs",
    "batches",
    "batch_frames",
    "per_frame",
    "rl_frames",
    "rl_per_frame",
    "max_actions",
}
_NONNEG_INT = {"eval_sequences", "episodes", "seed", "sequence_seed", "eval_seed"}
_POSITIVE = {"alpha", "context", "lr", "rl_lr"}
_NONNEG = {
    "lr_decay",
    "momentum",
    "weight_decay",
    "conf_weight",
    "jitter_xy",
    "jitter_scale",
    "jitter_aspect",
    "rl_jitter_xy",
    "rl_jitter_scale",
    "rl_jitter_aspect",
}


def _check(key: str, v: Any) -> Any:
    integer = key in _POSITIVE_INT | _NONNEG_INT
    if key in _POSITIVE_INT | _NONNEG_INT | _POSITIVE | _NONNEG | {"reward_iou"}:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not float(v).is_integer()):
            raise ValueError(f"expected {'an integer' if integer else 'a number'}, got {v!r}")
        low = 1 if key in _POSITIVE_INT else 0
        if v < low or (key in _POSITIVE and v <= 0) or (key == "reward_iou" and not 0 < v < 1):
            raise ValueError(f"out of range: {v!r}")
        return int(v) if integer else float(v)
    if key in ("baseline", "export", "colour_aug"):
        if not isinstance(v, bool):
            raise ValueError(f"expected true or false, got {v!r}")
        return v
    if key == "optimizer":
        if v not in ("sgd", "adam"):
            raise ValueError(f"expected sgd or adam, got {v!r}")
        return v
    if key in ("data", "eval_data"):
        if v is not None and not isinstance(v, str):
            raise ValueError(f"expected a folder path, got {v!r}")
        return v
    if key == "net":
        if not isinstance(v, dict):
            raise ValueError(f"expected a mapping, got {v!r}")
        return dict(v)
    if key == "image_size":
        ok = isinstance(v, (list, tuple)) and len(v) == 2
        if not ok or any(isinstance(x, bool) or not isinstance(x, int) or x < 32 for x in v):
            raise ValueError(f"expected [width, height] of integers >= 32, got {v!r}")
        return (int(v[0]), int(v[1]))
    raise AssertionError(key)  # pragma: no cover - every field is handled above


def make_config(values: dict | None = None, source: str = "config") -> ActionTrainConfig:
    """Defaults updated by ``values``; unknown keys and bad values raise ActionTrainConfigError naming them."""
    known = [f.name for f in fields(ActionTrainConfig)]
    out: dict[str, Any] = {}
    for key, value in (values or {}).items():
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ActionTrainConfigError(f"{source}: unknown key {key!r}{hint}")
        try:
            out[key] = _check(key, value)
        except ValueError as e:
            raise ActionTrainConfigError(f"{source}: {key}: {e}") from None
    cfg = ActionTrainConfig(**out)
    from uadlib.models.action_net import ActionNet, ActionNetConfig

    try:
        ActionNet(ActionNetConfig.from_dict(cfg.net))  # built once: a patch too small for the layers fails here
    except (TypeError, ValueError) as e:
        raise ActionTrainConfigError(f"{source}: net: {e}") from None
    return cfg


def load_config(path: str | os.PathLike | None, overrides: dict | None = None) -> ActionTrainConfig:
    """A YAML file's mapping (or none) plus ``overrides`` -> checked config."""
    values: dict = {}
    if path is not None:
        p = Path(path)
        text = None
        if p.is_file():
            try:
                text = p.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                raise ActionTrainConfigError(f"{p}: not a YAML text file (not UTF-8)") from None
        elif p.name == str(path):  # a bare name: a shipped recipe (``adnet-pursuit`` or ``adnet-pursuit.yaml``)
            from uadlib.core.resources import shipped_file

            shipped = shipped_file("recipes", str(path))
            text = shipped.read_text(encoding="utf-8") if shipped is not None else None
        if text is None:
            raise ActionTrainConfigError(f"{p}: no such config file (nor a shipped recipe)")
        try:
            loaded = yaml.safe_load(text)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            where = f" (line {mark.line + 1})" if mark is not None else ""
            raise ActionTrainConfigError(f"{p}: not valid YAML{where}") from None
        if loaded is None:  # an empty file is more likely a mistake than a wish for every default
            raise ActionTrainConfigError(f"{p}: empty; expected a mapping of settings")
        if not isinstance(loaded, dict):
            raise ActionTrainConfigError(f"{p}: expected a mapping of settings, got {type(loaded).__name__}")
        values = dict(loaded)
    make_config(values, str(path or "config"))  # the file alone must be valid, so errors name it
    return make_config({**values, **(overrides or {})}, str(path or "config"))
