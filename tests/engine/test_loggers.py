"""TensorBoard and MLflow loggers, read back with their own readers and compared with results.csv."""

import csv

import pytest

from uadlib.cli.train import main as cli_main
from uadlib.engine import loop as loop_module
from uadlib.engine.config import TrainConfigError, resolve_config
from uadlib.engine.trainer import Trainer, train

from .test_callbacks import base_cfg


@pytest.fixture(scope="module")
def readers():
    """TensorBoard's event reader and MLflow's client (the tests that need them skip without the packages)."""
    pytest.importorskip("tensorboard")
    pytest.importorskip("mlflow")
    pytest.importorskip("sqlalchemy")
    from mlflow.tracking import MlflowClient
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    return EventAccumulator, MlflowClient


def rows(run):
    with open(run / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def events(run, readers):
    acc = readers[0](str(run / "tensorboard"), size_guidance={"scalars": 0, "images": 0})
    acc.Reload()
    return acc


def mlflow_run(run, readers):
    client = readers[1](tracking_uri=f"sqlite:///{(run / 'mlflow' / 'mlflow.db').resolve().as_posix()}")
    run_id = (run / "mlflow" / "run_id").read_text().strip()
    return client, client.get_run(run_id)


@pytest.fixture(scope="module")
def tracked(uad_1cls, tmp_path_factory, readers):
    """A two-epoch run with both loggers, plots, and a callback recording the epochs it saw."""
    tmp = tmp_path_factory.mktemp("tracked")
    seen = []
    cfg = base_cfg(uad_1cls, tmp, loggers=["csv", "tensorboard", "mlflow"], plots=True, lr0=0.02)
    run = train(cfg, callbacks={"on_epoch_end": lambda trainer, info: seen.append(info["epoch"])})
    return run, seen


@pytest.mark.slow  # a two-epoch training with both loggers: about 16 s
def test_tensorboard_scalars_match_results_csv(tracked, readers):
    run, seen = tracked
    assert seen == [1, 2]
    acc = events(run, readers)
    log = rows(run)
    tags = acc.Tags()["scalars"]
    for col in ("train/box_loss", "train/cls_loss", "lr/pg0", "metrics/mAP50", "metrics/mAP50-95", "time"):
        assert col in tags, tags
        points = acc.Scalars(col)
        assert [p.step for p in points] == [1, 2]
        assert [p.value for p in points] == pytest.approx([float(r[col]) for r in log], rel=1e-5, abs=1e-7)
    images = acc.Tags()["images"]
    assert "plots/results" in images and "val/predictions" in images
    pred = acc.Images("val/predictions")[-1]
    assert pred.step == 2 and pred.width == 4 * 64 and pred.height == 64  # the four validation images


@pytest.mark.slow  # a two-epoch training with both loggers: about 16 s
def test_mlflow_params_metrics_and_artifacts(tracked, readers):
    run, _ = tracked
    client, mrun = mlflow_run(run, readers)
    assert mrun.info.status == "FINISHED" and mrun.info.run_name == run.name
    params = mrun.data.params
    assert (
        params["lr0"] == "0.02" and params["epochs"] == "2" and params["loggers"] == '["csv", "tensorboard", "mlflow"]'
    )
    log = rows(run)
    for col in ("train/box_loss", "lr/pg2", "metrics/mAP50", "speed/train_images_per_s"):
        history = client.get_metric_history(mrun.info.run_id, col)
        assert [m.step for m in history] == [1, 2]
        assert [m.value for m in history] == pytest.approx([float(r[col]) for r in log], rel=1e-5, abs=1e-7)
    top = {f.path for f in client.list_artifacts(mrun.info.run_id)}
    assert {"results.csv", "args.yaml", "plots"} <= top and "weights" not in top  # best.pt only when asked
    plots = {f.path for f in client.list_artifacts(mrun.info.run_id, "plots")}
    assert "plots/results.png" in plots
    assert (run / "mlflow" / "artifacts").is_dir()


@pytest.mark.slow  # two trainings and an MLflow store: about 25 s
def test_resume_keeps_logging_without_duplicate_steps(uad_1cls, tmp_path, monkeypatch, readers):
    cfg = base_cfg(uad_1cls, tmp_path, epochs=3, val=False, loggers=["tensorboard", "mlflow"])
    run_epoch = loop_module.EpochLoop.run

    def interrupted(self, epoch):
        if epoch == 2:
            raise KeyboardInterrupt  # killed during epoch 3: epochs 1 and 2 are saved and logged
        return run_epoch(self, epoch)

    with monkeypatch.context() as m:
        m.setattr(loop_module.EpochLoop, "run", interrupted)
        with pytest.raises(KeyboardInterrupt):
            train(cfg)
    run = tmp_path / "runs" / "exp"
    client, mrun = mlflow_run(run, readers)
    assert mrun.info.status == "KILLED"
    run_id = mrun.info.run_id
    Trainer.resume(run).fit()
    client, mrun = mlflow_run(run, readers)
    assert mrun.info.run_id == run_id and mrun.info.status == "FINISHED"
    assert [m.step for m in client.get_metric_history(run_id, "train/box_loss")] == [1, 2, 3]
    steps = [p.step for p in events(run, readers).Scalars("train/box_loss")]
    assert steps == [1, 2, 3]


def _without(monkeypatch, *packages):
    """Make ``packages`` look not installed to the config check."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name in packages else real(name, *a))


def test_a_bad_or_missing_logger_is_one_line_naming_the_key(monkeypatch):
    with pytest.raises(
        TrainConfigError, match=r"key 'loggers': unknown logger 'tensorbord'.*did you mean 'tensorboard'"
    ):
        resolve_config({"loggers": ["tensorbord"]})
    _without(monkeypatch, "mlflow", "alembic")
    with pytest.raises(
        TrainConfigError, match=r"key 'loggers': mlflow needs the packages mlflow, alembic: pip install "
    ):
        resolve_config(None, ["loggers=csv,mlflow"])
    # a tracking server of its own: no SQLite store, so no SQLAlchemy or Alembic needed
    with pytest.raises(TrainConfigError, match=r"needs the package mlflow: "):
        resolve_config({"loggers": ["mlflow"], "mlflow_uri": "http://localhost:5000"})
    assert resolve_config(None, ["loggers=tensorboard,csv"])["loggers"] == ["tensorboard", "csv"]


def test_uad_train_without_the_package_exits_2_before_training(tmp_path, monkeypatch, capsys):
    _without(monkeypatch, "tensorboard")
    rc = cli_main([f"project={tmp_path / 'runs'}", "loggers=[csv, tensorboard]", "progress=false"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err == (
        "uad-train: error: key 'loggers': tensorboard needs the package tensorboard: "
        'pip install "uadlib[tensorboard]"'
    )
    assert not (tmp_path / "runs").exists()
