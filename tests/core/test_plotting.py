"""Plots are optional: without matplotlib every plot is skipped with one warning line, never a traceback."""

from __future__ import annotations

import logging
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from uadlib.core import plotting


@pytest.fixture
def no_matplotlib(monkeypatch):
    """matplotlib made unimportable (``sys.modules[name] = None``) and the helper's cache emptied, both
    restored after the test."""
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    plotting.matplotlib_api.cache_clear()
    yield
    plotting.matplotlib_api.cache_clear()


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING and "matplotlib" in r.getMessage()]


def _curves(nc: int = 2) -> dict:
    x = np.linspace(0, 1, 11)
    return {
        "classes": np.arange(nc),
        "pr_recall": x,
        "pr_precision": np.tile(1 - x, (nc, 1)),
        "confidence": x,
        "precision": np.tile(x, (nc, 1)),
        "recall": np.tile(1 - x, (nc, 1)),
        "f1": np.tile(x * (1 - x), (nc, 1)),
    }


def test_helper_warns_once_and_plots_write_nothing(no_matplotlib, caplog, tmp_path):
    from uadlib.ablate.plot import plot_table
    from uadlib.engine.results import plot_results
    from uadlib.metrics.plots import plot_confusion_matrix, plot_metric_curve, plot_pr_curve

    caplog.set_level(logging.WARNING)
    assert plotting.matplotlib_api() is None and not plotting.have_matplotlib()
    (tmp_path / "results.csv").write_text("epoch,loss\n1,2.0\n2,1.5\n")
    assert plot_results(tmp_path / "results.csv") is None
    assert plot_pr_curve(_curves(), np.array([0.5, 0.6]), tmp_path / "pr.png") is None
    assert plot_metric_curve(_curves(), "f1", tmp_path / "f1.png") is None
    assert plot_confusion_matrix(np.eye(3), tmp_path / "cm.png") is None
    assert plot_table([{"arm": "a", "mAP50": 0.5, "params": 1e6}], tmp_path / "plot.png") is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]  # no file claimed or half written
    assert _warnings(caplog) == [plotting.MISSING_MESSAGE]
    assert plotting.MISSING_MESSAGE == "matplotlib is not installed: plots skipped (pip install 'uadlib[plots]')"
    with pytest.raises(ValueError, match="key must be"):  # a bad argument is still an error without matplotlib
        plot_metric_curve(_curves(), "map", tmp_path / "x.png")


def test_plots_written_with_matplotlib(tmp_path):
    pytest.importorskip("matplotlib")
    from uadlib.engine.results import plot_results
    from uadlib.metrics.plots import plot_pr_curve

    plotting.matplotlib_api.cache_clear()
    (tmp_path / "results.csv").write_text("epoch,loss\n1,2.0\n2,1.5\n")
    out = plot_results(tmp_path / "results.csv")
    assert out == tmp_path / "results.png" and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pr = plot_pr_curve(_curves(), np.array([0.5, 0.6]), tmp_path / "pr.png")
    assert pr is not None and pr.stat().st_size > 1000


@pytest.fixture
def tiny_val(tmp_path):
    """A 2-class untrained checkpoint and a YAML of three 64x48 images."""
    import cv2
    import torch

    from uadlib import build_model
    from uadlib.models import save_checkpoint

    torch.manual_seed(0)
    (tmp_path / "ds" / "images").mkdir(parents=True)
    (tmp_path / "ds" / "labels").mkdir()
    rng = np.random.default_rng(0)
    for k in range(3):
        cv2.imwrite(str(tmp_path / "ds" / "images" / f"im{k}.png"), rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
        (tmp_path / "ds" / "labels" / f"im{k}.txt").write_text("0 0.5 0.5 0.4 0.4\n1 0.2 0.3 0.1 0.2\n")
    (tmp_path / "data.yaml").write_text(f"path: {tmp_path / 'ds'}\ntrain: images\nval: images\nnames: [a, b]\n")
    ckpt = save_checkpoint(tmp_path / "w.pt", build_model("yolov8n.yaml", nc=2))
    return ckpt, tmp_path / "data.yaml"


def test_validate_without_matplotlib_returns_metrics(no_matplotlib, caplog, tiny_val, tmp_path):
    from uadlib.data import YOLODataset, build_dataloader
    from uadlib.engine.data_setup import eval_dataset
    from uadlib.engine.validator import validate
    from uadlib.models import load_model

    caplog.set_level(logging.WARNING)
    ckpt, data_yaml = tiny_val
    data = eval_dataset(str(data_yaml))
    dataset = YOLODataset(data["val"], imgsz=64, augment=False, nc=data["nc"], name="val")
    loader = build_dataloader(dataset, 2, workers=0, shuffle=False)
    res = validate(load_model(ckpt), loader, names=data["names"], save_dir=tmp_path / "val", plots=True)
    assert {"map50", "map50_95", "mp", "mr"} <= set(res) and res["plots"] == []
    assert not list((tmp_path / "val").glob("*.png")) and (tmp_path / "val" / "metrics.json").is_file()
    assert _warnings(caplog) == [plotting.MISSING_MESSAGE]


def test_uad_val_without_matplotlib_prints_one_warning(tiny_val, tmp_path):
    """The command in a fresh interpreter where matplotlib cannot be imported: exit 0, metrics, one warning."""
    ckpt, data_yaml = tiny_val
    args = [str(ckpt), "--data", str(data_yaml), "--imgsz", "64", "--workers", "0", "--project", str(tmp_path / "r")]
    code = textwrap.dedent(
        f"""
        import sys
        sys.modules["matplotlib"] = None  # what an environment without the [plots] extra sees
        from uadlib.cli.val import main
        raise SystemExit(main({args!r}))
        """
    )
    env = {"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "Traceback" not in run.stderr
    said = [line for line in (run.stdout + run.stderr).splitlines() if "matplotlib" in line]
    assert said == [plotting.MISSING_MESSAGE]
    assert "mAP50-95" in run.stdout and "Results saved to" in run.stdout
    assert not list((tmp_path / "r").rglob("*.png"))


def test_training_with_plots_on_without_matplotlib_ends_cleanly(no_matplotlib, caplog, tmp_path):
    """The trainer's results.png and its final validation's curves are skipped; the run and its metrics stand."""
    from uadlib.data.synth import make_uad_dataset
    from uadlib.engine import train
    from uadlib.models.zoo import resolve_config

    caplog.set_level(logging.WARNING)
    data = make_uad_dataset(tmp_path / "uad", n_train=4, n_val=2, imgsz=64, seed=0, merge_classes=True)
    model, _ = resolve_config("yolov8.yaml")
    model["scales"], model["scale"] = {"t": [0.33, 0.0625, 1024]}, "t"
    cfg = {"model": model, "data": str(data), "imgsz": 64, "epochs": 1, "batch": 4, "nbs": 4, "workers": 0}
    cfg.update(project=str(tmp_path / "runs"), progress=False, verbose=False, plots=True, close_mosaic=0)
    run = train(cfg)
    assert (run / "weights" / "best.pt").is_file() and (run / "results.csv").is_file()
    assert (run / "metrics.json").is_file()  # the final validation of best.pt ran
    assert not list(run.glob("*.png"))
    assert _warnings(caplog) == [plotting.MISSING_MESSAGE]


def test_the_simulations_and_the_action_trainer_plot_through_the_same_helper(no_matplotlib, caplog, tmp_path):
    """The flight, mission and road figures and Fig. 10's rewards: no file and the one warning without
    matplotlib, as the training side's plots (each used to import pyplot itself)."""
    from uadlib.engine.action.run import plot_rewards
    from uadlib.sim.flight.plots import plot_flight
    from uadlib.sim.mission.plots import plot_missions
    from uadlib.sim.road.plots import plot_road_comparison, plot_road_trajectories

    caplog.set_level(logging.WARNING)
    unused = object()  # each returns before it reads its results
    assert plot_flight([unused], tmp_path / "f.png") is None  # type: ignore[list-item]
    assert plot_missions({}, unused, str(tmp_path / "m.png")) is None  # type: ignore[arg-type]
    assert plot_road_comparison({}, tmp_path / "r.png") is None
    assert plot_road_trajectories({}, tmp_path / "t.png") is None
    assert plot_rewards([0.5, -0.5], tmp_path / "reward.png") is None
    assert list(tmp_path.iterdir()) == []
    assert _warnings(caplog) == [plotting.MISSING_MESSAGE]
