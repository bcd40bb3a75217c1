"""The training configuration: one flat mapping of model, data and hyperparameters.

Every key has a default (:data:`DEFAULTS`); a recipe YAML and ``key=value`` overrides replace
some of them. Unknown keys fail with the closest known key (difflib), values are checked for type
and range, and command-line values are parsed as YAML scalars (``lr0=1e-3``, ``cos_lr=true``,
``weights=null``). The defaults are paper 000's training setup (Section 4.2.1: SGD, lr0 0.01,
momentum 0.937, weight decay 5e-4, batch 8, 300 epochs, 640 px) and the YOLO ecosystem's usual
values for everything the paper leaves open.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Callable, Iterable, Mapping
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import yaml

from uadlib.core.resources import local_or_shipped, shipped_hint
from uadlib.data.augment.defaults import DEFAULT_AUG


class TrainConfigError(ValueError):
    """A training configuration that cannot be used; the message names the key (and the file)."""


def _num(
    lo: float | None = None,
    hi: float | None = None,
    integer: bool = False,
    lo_open: bool = False,
    optional: bool = False,
) -> Callable[[Any], str | None]:
    """A check for a number within bounds; returns an error text or None."""

    def check(v: Any) -> str | None:
        if v is None and optional:
            return None
        kind = "an integer" if integer else "a number"
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not float(v).is_integer()):
            return f"expected {kind}, got {v!r}"
        if lo is not None and (v <= lo if lo_open else v < lo):
            return f"expected {kind} {'>' if lo_open else '>='} {lo}, got {v!r}"
        if hi is not None and v > hi:
            return f"expected {kind} <= {hi}, got {v!r}"
        return None

    return check


def _bool(v: Any) -> str | None:
    return None if isinstance(v, bool) else f"expected true or false, got {v!r}"


def _str(optional: bool = False, choices: Iterable[str] | None = None) -> Callable[[Any], str | None]:
    choices = tuple(choices) if choices else None

    def check(v: Any) -> str | None:
        if v is None and optional:
            return None
        if not isinstance(v, (str, os.PathLike)):
            return f"expected a string, got {v!r}"
        if choices and str(v) not in choices:
            close = difflib.get_close_matches(str(v), choices, n=1)
            return f"expected one of {choices}, got {v!r}" + (f"; did you mean {close[0]!r}?" if close else "")
        return None

    return check


def _model(v: Any) -> str | None:
    if isinstance(v, (str, os.PathLike, dict)):
        return None
    return f"expected a zoo name, a YAML path or a mapping, got {v!r}"


def _balance(v: Any) -> str | None:
    ok = v is None or (isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) for x in v))
    return None if ok else f"expected null or a list of numbers, got {v!r}"


def _loggers(v: Any) -> str | None:
    names = v.split(",") if isinstance(v, str) else v  # loggers=tensorboard,mlflow on the command line
    if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
        return f"expected a list of logger names {LOGGERS}, got {v!r}"
    for name in (n.strip() for n in names):
        if name not in LOGGERS:
            close = difflib.get_close_matches(name, LOGGERS, n=1)
            return f"unknown logger {name!r} (known: {', '.join(LOGGERS)})" + (
                f"; did you mean {close[0]!r}?" if close else ""
            )
    return None


OPTIMIZERS = ("SGD", "AdamW", "Adam")
LOGGERS = ("csv", "tensorboard", "mlflow")
# the packages a logger imports, and the extra that installs them; the local MLflow store is SQLite
LOGGER_PACKAGES = {"tensorboard": ("tensorboard",), "mlflow": ("mlflow",)}
SQLITE_PACKAGES = ("sqlalchemy", "alembic")
AUG_HELP = {
    "hsv_h": "hue shift, fraction of the hue circle (+-)",
    "hsv_s": "saturation gain range (1 +- hsv_s)",
    "hsv_v": "value gain range (1 +- hsv_v)",
    "degrees": "rotation range (+- degrees)",
    "translate": "translation, fraction of the image (+-)",
    "scale": "zoom range (1 +- scale)",
    "shear": "shear range (+- degrees)",
    "fliplr": "probability of a left-right flip",
    "flipud": "probability of an up-down flip",
    "mosaic": "probability of a 4-image mosaic",
    "mixup": "probability of mixup with a second sample",
    "close_mosaic": "final epochs without mosaic and mixup",
}

# (key, default, check, meaning) per group; the order is the order of args.yaml and of docs/training.md
GROUPS: dict[str, list[tuple[str, Any, Callable[[Any], str | None], str]]] = {
    "model and data": [
        ("model", "yolov8n.yaml", _model, "zoo name, model YAML path, or an inline model mapping"),
        ("weights", None, _str(optional=True), "checkpoint to start from (shape-matching tensors are loaded)"),
        ("data", None, _str(optional=True), "dataset YAML (a path or a name in configs/data/); null: synthetic UAD"),
        ("imgsz", 640, _num(32, integer=True), "training and validation image size (pixels, square)"),
        ("single_cls", False, _bool, "train every class as one (paper 000's single 'obstacle' class)"),
        ("cache_images", False, _bool, "keep resized training images in memory"),
        ("workers", 8, _num(0, integer=True), "data-loading worker processes per rank (capped by the CPU count)"),
        (
            "threads",
            None,
            _num(1, integer=True, optional=True),
            "intra-op threads of each training process (null: automatic, from the cores it may use)",
        ),
    ],
    "optimisation": [
        ("epochs", 300, _num(1, integer=True), "training epochs (the learning-rate schedule's length)"),
        (
            "extra_epochs",
            0,
            _num(0, integer=True),
            "epochs trained after `epochs` at the schedule's final learning rate (lr0 * lrf); a resume may raise it",
        ),
        ("batch", 8, _num(1, integer=True), "images per optimizer step over all ranks (split across DDP ranks)"),
        ("nbs", 64, _num(1, integer=True), "nominal batch size: gradients are accumulated to about this many images"),
        ("optimizer", "SGD", _str(choices=OPTIMIZERS), "SGD (Nesterov momentum), AdamW or Adam"),
        ("lr0", 0.01, _num(0, lo_open=True), "initial learning rate"),
        ("lrf", 0.01, _num(0, 1), "final learning rate as a fraction of lr0"),
        ("cos_lr", False, _bool, "cosine instead of linear learning-rate decay"),
        ("momentum", 0.937, _num(0, 1), "SGD momentum / Adam beta1"),
        ("weight_decay", 0.0005, _num(0), "weight decay of conv / linear weights (none on norms and biases)"),
        ("warmup_epochs", 3.0, _num(0), "warm-up length in epochs (at least 100 iterations when > 0)"),
        ("warmup_momentum", 0.8, _num(0, 1), "momentum at the start of warm-up"),
        ("warmup_bias_lr", 0.1, _num(0), "bias learning rate at the start of warm-up"),
        ("clip_grad", 10.0, _num(0), "gradient-norm clipping (0: off)"),
        ("ema", True, _bool, "keep an exponential moving average of the weights (validated and saved)"),
        ("ema_decay", 0.9999, _num(0, 1), "EMA decay after its ramp"),
        ("ema_tau", 2000.0, _num(0, lo_open=True), "EMA ramp: decay * (1 - exp(-updates / tau))"),
        ("amp", True, _bool, "mixed precision (CUDA only; ignored on CPU)"),
        ("nan_abort", 100, _num(1, integer=True), "abort after this many consecutive non-finite steps"),
    ],
    "loss (null: the loss's own default)": [
        ("box", None, _num(0, optional=True), "box-term gain (v8: 7.5, v5: 0.05)"),
        ("cls", None, _num(0, optional=True), "class-term gain (0.5)"),
        ("dfl", None, _num(0, optional=True), "distribution-focal-loss gain (v8, OBB: 1.5)"),
        ("obj", None, _num(0, optional=True), "objectness gain (v5: 1.0)"),
        ("iou_type", None, _str(optional=True), "box term: ciou, giou, diou, eiou, efficiciou ... (OBB: probiou ...)"),
        ("topk", None, _num(1, integer=True, optional=True), "task-aligned assigner candidates per box (10)"),
        ("alpha", None, _num(0, optional=True), "task-aligned assigner class-score exponent (0.5)"),
        ("beta", None, _num(0, optional=True), "task-aligned assigner IoU exponent (6.0)"),
        ("anchor_t", None, _num(1, optional=True), "v5 anchor-matching ratio threshold (4.0)"),
        ("balance", None, _balance, "v5 objectness level weights (null: 4.0, 1.0, 0.4)"),
        ("min_size", None, _num(0, optional=True), "OBB: ignore targets narrower than this (pixels, 2.0)"),
        ("v5_gain_scaling", True, _bool, "v5: scale gains by levels, classes and image size as YOLOv5 does"),
    ],
    "augmentation": [
        (k, v, _num(0, integer=k == "close_mosaic"), AUG_HELP.get(k, "see docs/data.md"))
        for k, v in DEFAULT_AUG.items()
    ],
    "validation and early stopping": [
        ("val", True, _bool, "validate the EMA weights after every epoch"),
        ("conf", 0.001, _num(0, 1), "validation confidence threshold"),
        ("iou", 0.7, _num(0, 1), "validation NMS IoU threshold"),
        ("max_det", 300, _num(1, integer=True), "detections kept per image"),
        ("patience", 100, _num(0, integer=True), "stop after this many epochs without a better fitness (0: never)"),
        ("plots", True, _bool, "results.png and the final validation's curves"),
    ],
    "run": [
        ("project", "runs/train", _str(), "parent folder of run directories"),
        ("name", "exp", _str(), "run name: project/name, incremented (exp, exp2, ...) unless exist_ok"),
        ("exist_ok", False, _bool, "reuse project/name instead of incrementing"),
        ("seed", 0, _num(0, integer=True), "seed of every random generator"),
        ("deterministic", True, _bool, "deterministic algorithms (slower on GPU)"),
        ("device", None, _str(optional=True), "cpu, 0, cuda:0 ... (null: CUDA when available; DDP: LOCAL_RANK)"),
        ("save_period", 0, _num(0, integer=True), "also keep weights/epochN.pt every N epochs (0: off)"),
        ("progress", True, _bool, "progress bars (rank 0)"),
        ("verbose", True, _bool, "print the run summary and per-epoch lines (rank 0)"),
        ("log_interval", 10, _num(1, integer=True), "batches between progress-bar loss updates (one host sync each)"),
    ],
    "experiment tracking": [
        ("loggers", ["csv"], _loggers, "csv (results.csv, always written), tensorboard, mlflow (rank 0)"),
        ("mlflow_uri", None, _str(optional=True), "MLflow tracking URI (null: MLFLOW_TRACKING_URI, else RUN/mlflow)"),
        ("mlflow_weights", False, _bool, "also log weights/best.pt as an MLflow artifact"),
    ],
}

DEFAULTS: dict[str, Any] = {k: v for rows in GROUPS.values() for k, v, _, _ in rows}
_CHECKS = {k: c for rows in GROUPS.values() for k, _, c, _ in rows}
INT_KEYS = (
    "imgsz",
    "workers",
    "threads",
    "epochs",
    "extra_epochs",
    "batch",
    "nbs",
    "nan_abort",
    "topk",
    "close_mosaic",
    "max_det",
    "patience",
    "seed",
    "save_period",
    "log_interval",
)
# string keys whose values YAML may read as numbers (device=0, name=2) are taken as strings
STR_KEYS = ("model", "weights", "data", "iou_type", "optimizer", "project", "name", "device", "mlflow_uri")
# keys a resumed run may change: they do not affect the numbers its epochs compute (extra_epochs only
# adds epochs after the schedule's end, so a run given more of them continues exactly where it stopped)
RESUME_OVERRIDABLE = (
    "extra_epochs",
    "device",
    "workers",
    "threads",
    "progress",
    "verbose",
    "plots",
    "log_interval",
    "save_period",
    "loggers",
    "mlflow_uri",
    "mlflow_weights",
)


def epoch_budget(cfg: Mapping[str, Any]) -> int:
    """The epochs a run trains at most: the schedule's ``epochs`` and the ``extra_epochs`` after it."""
    return int(cfg["epochs"]) + int(cfg.get("extra_epochs", 0))


def suggest(key: str, known: Iterable[str]) -> str:
    close = difflib.get_close_matches(str(key), list(known), n=3, cutoff=0.6)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def parse_overrides(items: Iterable[str]) -> dict[str, Any]:
    """``["lr0=0.001", "cos_lr=true"]`` -> ``{"lr0": 0.001, "cos_lr": True}`` (values as YAML scalars)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise TrainConfigError(f"override {item!r}: expected key=value")
        try:
            out[key] = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError:
            out[key] = text  # not YAML: keep the raw string, the type check reports it if wrong
        if isinstance(out[key], str) and key not in STR_KEYS:
            out[key] = _number(out[key])
    return out


def _normalise(cfg: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(cfg)
    for key, value in out.items():
        if key in STR_KEYS and isinstance(value, (int, float)) and not isinstance(value, bool):
            out[key] = str(value)
        elif isinstance(value, os.PathLike):
            out[key] = str(value)
        elif isinstance(value, str) and key not in STR_KEYS:
            out[key] = _number(value)
        if key == "optimizer" and isinstance(value, str):  # sgd, adamw ... in any case
            out[key] = {o.lower(): o for o in OPTIMIZERS}.get(value.lower(), value)
    return out


def _number(text: str) -> Any:
    """PyYAML reads ``1e-3`` (no dot) as a string (YAML 1.1); take such numbers as numbers."""
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def check_config(cfg: Mapping[str, Any], where: str = "config") -> None:
    """Raise :class:`TrainConfigError` for unknown keys (with suggestions) and bad values."""
    for key, value in cfg.items():
        if key not in _CHECKS:
            raise TrainConfigError(f"{where}: unknown key {key!r}{suggest(key, DEFAULTS)}")
        problem = _CHECKS[key](value)
        if problem:
            raise TrainConfigError(f"{where}: key {key!r}: {problem}")


def locate_recipe(path: str | os.PathLike) -> Path | Traversable:
    """A recipe file, or the name of a recipe shipped with the package (``quickstart.yaml``, ``quickstart``)."""
    found = local_or_shipped("recipes", path)
    if found is None:
        hint = shipped_hint("recipes", path, "recipes")
        raise TrainConfigError(f"training config {path} is neither a file nor a shipped recipe; {hint}")
    return found


def read_config_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read, normalise and check a recipe (a file, or a shipped recipe's name)."""
    source = locate_recipe(path)
    try:
        data = yaml.safe_load(source.read_text(encoding="utf-8"))
    except yaml.YAMLError as e:
        raise TrainConfigError(f"{source}: not valid YAML: {e}") from None
    except UnicodeDecodeError:
        raise TrainConfigError(f"{source}: not a YAML text file (not UTF-8)") from None
    if data is None:  # an empty file is a broken recipe, not the defaults
        raise TrainConfigError(f"{source}: the recipe is empty")
    if not isinstance(data, dict):
        raise TrainConfigError(f"{source}: expected a mapping of training keys at the top level")
    data = _normalise(data)
    check_config(data, str(source))
    # a shipped recipe names zoo and dataset configs, never files beside it
    return _relative_to(data, source.parent) if isinstance(source, Path) else data


def _relative_to(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """Paths in a recipe that do not exist from the working directory are tried from the recipe's folder."""
    out = dict(data)
    for key in ("data", "weights", "model"):
        v = out.get(key)
        if isinstance(v, str) and not Path(v).expanduser().is_absolute() and not Path(v).exists():
            candidate = folder / v
            if candidate.exists():
                out[key] = str(candidate)
    return out


def resolve_config(
    cfg: Mapping[str, Any] | str | os.PathLike | None = None, overrides: Mapping[str, Any] | Iterable[str] | None = None
) -> dict[str, Any]:
    """Defaults <- the recipe (a mapping or a YAML path) <- overrides; checked; plain data."""
    if cfg is None:
        base: dict[str, Any] = {}
    elif isinstance(cfg, (str, os.PathLike)):
        base = read_config_file(cfg)
    elif isinstance(cfg, Mapping):
        base = _normalise(cfg)
        check_config(base, "config")
    else:
        raise TrainConfigError(f"config must be a mapping or a YAML path, got {type(cfg).__name__}")
    if overrides is not None and not isinstance(overrides, Mapping):
        overrides = parse_overrides(overrides)
    extra = _normalise(overrides or {})
    check_config(extra, "override")
    out = {**DEFAULTS, **base, **extra}
    for key in INT_KEYS:
        if out[key] is not None:
            out[key] = int(out[key])
    out["loggers"] = _logger_list(out["loggers"])
    check_logger_packages(out)
    return out


def _logger_list(value: str | Iterable[str]) -> list[str]:
    """``tensorboard,mlflow`` (a command-line value) or a list -> a list of names, each once, in order."""
    names = value.split(",") if isinstance(value, str) else list(value)
    return list(dict.fromkeys(n.strip() for n in names if n.strip()))


def check_logger_packages(cfg: Mapping[str, Any]) -> None:
    """Raise :class:`TrainConfigError` (one line, naming the extra) when a logger's package is missing."""
    from importlib.util import find_spec

    for name in cfg["loggers"]:
        needed: tuple[str, ...] = LOGGER_PACKAGES.get(name, ())
        uri = cfg.get("mlflow_uri") or os.environ.get("MLFLOW_TRACKING_URI")
        if name == "mlflow" and (not uri or str(uri).startswith("sqlite")):
            needed += SQLITE_PACKAGES
        missing = [p for p in needed if find_spec(p) is None]
        if missing:
            raise TrainConfigError(
                f"key 'loggers': {name} needs the package{'s' if len(missing) > 1 else ''} {', '.join(missing)}: "
                f'pip install "uadlib[{name}]"'
            )


def dump_config(cfg: Mapping[str, Any]) -> str:
    """The config as YAML, in the documented key order."""
    return yaml.safe_dump({k: cfg[k] for k in DEFAULTS if k in cfg}, sort_keys=False)
