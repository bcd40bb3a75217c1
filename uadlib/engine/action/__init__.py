"""Training of the action-decision tracker (paper 001, Sec. 2.1; after ADNet): supervised, then REINFORCE.

``train(config) -> ActionTrainResult`` is the whole run of ``uad-track-train`` (a notebook calls the
same); ``train_actions(cfg, sequences, run_dir)`` trains on sequences in memory. The modules:
:mod:`~uadlib.engine.action.config` (the settings), :mod:`~uadlib.engine.action.data` (jittered
samples and episodes), :mod:`~uadlib.engine.action.loop` (the two stages' steps),
:mod:`~uadlib.engine.action.checkpoint` (the checkpoint format) and :mod:`~uadlib.engine.action.run`
(the run folder). The ONNX exporter is :func:`uadlib.export.export_action_net`; the tracker that
runs the exported file is :class:`uadlib.track.adnet.ActionTracker`.

``import uadlib.engine`` does not load this package (it reads the deployment side's action set).
"""

from uadlib.engine.action.checkpoint import CHECKPOINT_FORMAT, net_from_checkpoint, read_action_checkpoint
from uadlib.engine.action.config import ActionTrainConfig, ActionTrainConfigError, load_config, make_config
from uadlib.engine.action.run import (
    ActionTrainResult,
    evaluate_onnx,
    export_run,
    load_training_sequences,
    train,
    train_actions,
)

__all__ = [
    "CHECKPOINT_FORMAT",
    "ActionTrainConfig",
    "ActionTrainConfigError",
    "ActionTrainResult",
    "evaluate_onnx",
    "export_run",
    "load_config",
    "load_training_sequences",
    "make_config",
    "net_from_checkpoint",
    "read_action_checkpoint",
    "train",
    "train_actions",
]
