"""Experiment tracking: TensorBoard and MLflow loggers, as training callbacks (rank 0).

The ``loggers`` config key names them (``[csv]`` by default; results.csv is always written, since
resume, the plots and ``uad-ablate`` read it). Each logger is an object with methods named like
callback events (:mod:`uadlib.engine.callbacks`), logging the same values as results.csv:

* ``tensorboard``: every results.csv column as a scalar per epoch (step = epoch, 1-based) and, at
  the end, the run's plots and one validation batch with the best weights' detections as images,
  under ``RUN/tensorboard/``.
* ``mlflow``: the config as parameters, the results.csv columns as metrics (step = epoch) and
  results.csv, args.yaml and the plots (``mlflow_weights``: weights/best.pt too) as artifacts; by
  default to a SQLite store under the run (``RUN/mlflow/mlflow.db``, artifacts in
  ``RUN/mlflow/artifacts``), else to ``mlflow_uri`` or ``MLFLOW_TRACKING_URI``.

The packages are imported only when a run starts; their presence is checked with the config
(:func:`uadlib.engine.config.check_logger_packages`).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

PLOTS = ("results.png", "PR_curve.png", "F1_curve.png", "P_curve.png", "R_curve.png", "confusion_matrix.png")
EXPERIMENT = "uadlib"  # the MLflow experiment, unless MLFLOW_EXPERIMENT_NAME names another
PARAM_LIMIT = 6000  # MLflow's longest parameter value (characters)


def scalars(row: Mapping[str, Any]) -> dict[str, float]:
    """The numeric columns of a results.csv row, but the epoch (it is the step)."""
    return {
        k: float(v)
        for k, v in row.items()
        if k != "epoch" and isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
    }


def plot_files(run_dir: Path) -> list[Path]:
    return [run_dir / name for name in PLOTS if (run_dir / name).is_file()]


class TensorBoardLogger:
    """Scalars every epoch and images at the end, to ``RUN/tensorboard/`` (``tensorboard --logdir``)."""

    def __init__(self) -> None:
        self.writer: Any = None
        self.step = 0

    def on_train_start(self, trainer: Any) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.step = int(trainer.start_epoch)
        # a resumed run discards what an interrupted run logged after its last checkpoint
        purge = self.step + 1 if self.step else None
        self.writer = SummaryWriter(log_dir=str(Path(trainer.run_dir) / "tensorboard"), purge_step=purge)

    def on_epoch_end(self, trainer: Any, info: Mapping[str, Any]) -> None:
        self.step = int(info["epoch"])
        for key, value in scalars(info["row"]).items():
            self.writer.add_scalar(key, value, self.step)
        self.writer.flush()

    def on_fit_end(self, trainer: Any, run_dir: Path) -> None:
        for path in plot_files(Path(run_dir)):
            img = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if img is not None:
                self.writer.add_image(f"plots/{path.stem}", img[..., ::-1].copy(), self.step, dataformats="HWC")
        grid = prediction_grid(trainer)
        if grid is not None:
            self.writer.add_image("val/predictions", grid, self.step, dataformats="HWC")
        self.close()

    def on_exception(self, trainer: Any, error: BaseException) -> None:
        self.close()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


@torch.no_grad()
def prediction_grid(trainer: Any, n: int = 8, conf: float = 0.25) -> np.ndarray | None:
    """The first validation batch (up to ``n`` images) with best.pt's boxes drawn, side by side (RGB HWC).

    Only for detection models with a validation set; one forward pass, on the run's device.
    """
    from uadlib.models import load_model
    from uadlib.ops.nms import non_max_suppression

    best = Path(trainer.run_dir) / "weights" / "best.pt"
    if trainer.val_loader is None or trainer.task != "detect" or not best.is_file():
        return None
    batch = next(iter(trainer.val_loader), None)
    if batch is None:
        return None
    model = load_model(best).to(trainer.device).eval()
    imgs = batch["img"][:n]
    out = model(imgs.to(trainer.device).float() / 255)
    out = out[0] if isinstance(out, (list, tuple)) else out
    dets = non_max_suppression(out.float(), conf_thres=conf, iou_thres=float(trainer.cfg["iou"]), max_det=100)
    tiles = []
    for img, det in zip(imgs, dets):
        tile = np.ascontiguousarray(img.permute(1, 2, 0).cpu().numpy())  # RGB HWC uint8
        for x1, y1, x2, y2, *_ in det.cpu().tolist():
            cv2.rectangle(tile, (int(x1), int(y1)), (int(x2), int(y2)), (255, 64, 0), 1)
        tiles.append(tile)
    return np.concatenate(tiles, axis=1) if tiles else None


class MLflowLogger:
    """Parameters, metrics per epoch and artifacts of a run, to an MLflow tracking store."""

    def __init__(self) -> None:
        self.client: Any = None
        self.run_id: str | None = None

    def on_train_start(self, trainer: Any) -> None:
        from mlflow.tracking import MlflowClient

        run_dir = Path(trainer.run_dir).resolve()
        folder = run_dir / "mlflow"
        folder.mkdir(parents=True, exist_ok=True)
        uri, artifacts = tracking_store(trainer.cfg, folder)
        self.client = client = MlflowClient(tracking_uri=uri)
        name = os.environ.get("MLFLOW_EXPERIMENT_NAME") or EXPERIMENT
        experiment = client.get_experiment_by_name(name)
        eid = experiment.experiment_id if experiment else client.create_experiment(name, artifact_location=artifacts)
        id_file = folder / "run_id"
        if trainer.start_epoch and self._continue(id_file):  # a resumed run goes on in the same MLflow run
            return  # its parameters are logged already (MLflow refuses to change one)
        run = client.create_run(eid, run_name=run_dir.name, tags={"uadlib.run_dir": str(run_dir)})
        self.run_id = run.info.run_id
        id_file.write_text(self.run_id, encoding="utf-8")
        self._log_params(trainer.cfg)

    def _continue(self, id_file: Path) -> bool:
        """Take up the MLflow run recorded in ``id_file``; False when there is none in this store."""
        from mlflow.exceptions import MlflowException

        if not id_file.is_file():
            return False
        run_id = id_file.read_text(encoding="utf-8").strip()
        try:
            self.client.get_run(run_id)
        except MlflowException:  # another store than the interrupted run's (mlflow_uri changed): a new run
            return False
        self.run_id = run_id
        self.client.update_run(run_id, status="RUNNING")
        return True

    def _log_params(self, cfg: Mapping[str, Any]) -> None:
        from mlflow.entities import Param

        params = [Param(k, param_text(v)) for k, v in cfg.items()]
        for i in range(0, len(params), 100):  # MLflow takes at most 100 parameters per request
            self.client.log_batch(self.run_id, params=params[i : i + 100])

    def on_epoch_end(self, trainer: Any, info: Mapping[str, Any]) -> None:
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        step = int(info["epoch"])
        metrics = [Metric(k, v, now, step) for k, v in scalars(info["row"]).items()]
        self.client.log_batch(self.run_id, metrics=metrics)

    def on_fit_end(self, trainer: Any, run_dir: Path) -> None:
        run_dir = Path(run_dir)
        for name in ("results.csv", "args.yaml"):
            if (run_dir / name).is_file():
                self.client.log_artifact(self.run_id, str(run_dir / name))
        for path in plot_files(run_dir):
            self.client.log_artifact(self.run_id, str(path), artifact_path="plots")
        best = run_dir / "weights" / "best.pt"
        if trainer.cfg["mlflow_weights"] and best.is_file():
            self.client.log_artifact(self.run_id, str(best), artifact_path="weights")
        self.client.set_terminated(self.run_id, status="FINISHED")

    def on_exception(self, trainer: Any, error: BaseException) -> None:
        if self.client is not None and self.run_id is not None:
            status = "KILLED" if isinstance(error, KeyboardInterrupt) else "FAILED"
            self.client.set_terminated(self.run_id, status=status)


def tracking_store(cfg: Mapping[str, Any], folder: Path) -> tuple[str, str | None]:
    """(tracking URI, artifact location of a new experiment): ``mlflow_uri``, ``MLFLOW_TRACKING_URI`` or local.

    The local store is SQLite: MLflow 3 refuses its plain file store unless ``MLFLOW_ALLOW_FILE_STORE``
    is set, and a database file keeps the run in one place.
    """
    uri = cfg.get("mlflow_uri") or os.environ.get("MLFLOW_TRACKING_URI")
    if uri:
        return str(uri), None
    return f"sqlite:///{(folder / 'mlflow.db').as_posix()}", (folder / "artifacts").as_uri()


def param_text(value: Any) -> str:
    """A config value as an MLflow parameter: JSON for mappings and lists, cut to MLflow's limit."""
    text = json.dumps(value, sort_keys=True, default=str) if isinstance(value, (dict, list, tuple)) else str(value)
    return text if len(text) <= PARAM_LIMIT else text[: PARAM_LIMIT - 3] + "..."


LOGGERS: dict[str, type | None] = {"csv": None, "tensorboard": TensorBoardLogger, "mlflow": MLflowLogger}


def build_loggers(names: list[str]) -> list[Any]:
    """The logger objects of the ``loggers`` key (``csv`` is the trainer's own results.csv: none)."""
    out = []
    for name in names:
        cls = LOGGERS[name]
        if cls is not None:
            out.append(cls())
    return out
