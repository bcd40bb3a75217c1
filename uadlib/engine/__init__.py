"""Training and validation: the trainer, its config, EMA, optimizer groups and schedules, DDP helpers.

``train(cfg) -> run directory`` and ``resume(run_dir)`` are the notebook entry points;
``uad-train`` (``uadlib.cli.train``) is the command line. ``validate`` evaluates a model on a loader.
The action-decision tracker's training is the subpackage ``uadlib.engine.action``, not imported here.
"""

from uadlib.core.files import increment_path
from uadlib.engine.config import DEFAULTS, TrainConfigError, parse_overrides, resolve_config
from uadlib.engine.ema import ModelEMA
from uadlib.engine.guard import NonFiniteGuard, NonFiniteLossError
from uadlib.engine.optim import build_optimizer, lr_factor, param_groups
from uadlib.engine.results import plot_results
from uadlib.engine.sampling import EpochSampler, SeededDataset
from uadlib.engine.trainer import Trainer, load_pretrained, resume, train
from uadlib.engine.validator import validate

__all__ = [
    "DEFAULTS",
    "EpochSampler",
    "ModelEMA",
    "NonFiniteGuard",
    "NonFiniteLossError",
    "SeededDataset",
    "TrainConfigError",
    "Trainer",
    "build_optimizer",
    "increment_path",
    "load_pretrained",
    "lr_factor",
    "param_groups",
    "parse_overrides",
    "plot_results",
    "resolve_config",
    "resume",
    "train",
    "validate",
]
