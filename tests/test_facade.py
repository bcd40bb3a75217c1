"""The package root's facade: six names, each loaded on first use (``import uadlib`` imports no torch), none
shadowing a subpackage; ``uadlib.train`` returns the run's folder, checkpoints, epochs and final metrics."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import types
from pathlib import Path

import pytest

import uadlib

FACADE = ["Detector", "build_model", "export_model", "load_model", "train", "val"]

_spec = importlib.util.spec_from_file_location("_engine_conftest", Path(__file__).parent / "engine" / "conftest.py")
assert _spec is not None and _spec.loader is not None
_engine = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_engine)


def _python(code: str) -> str:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_import_uadlib_loads_no_torch_until_a_facade_name_is_used():
    out = _python(
        "import sys, types, uadlib\n"
        "print('torch' in sys.modules, set(uadlib.__all__) <= set(dir(uadlib)))\n"
        "f = uadlib.export_model\n"  # the facade's export first, then the subpackage of the same stem
        "import uadlib.export as sub\n"
        "print('torch' in sys.modules, isinstance(uadlib.export, types.ModuleType), f is sub.export_detector)\n"
    )
    assert out.split() == ["False", "True", "True", "True", "True"]


def test_all_lists_exactly_the_facade():
    assert sorted(uadlib.__all__) == FACADE
    assert set(FACADE) <= set(dir(uadlib))


def test_each_name_is_the_library_function_it_stands_for():
    from uadlib.engine.evaluate import train, val
    from uadlib.export import export_detector
    from uadlib.models import build_model, load_model
    from uadlib.runtime import Detector

    expected = [Detector, build_model, export_detector, load_model, train, val]
    assert [getattr(uadlib, n) for n in FACADE] == expected
    with pytest.raises(AttributeError, match="has no attribute 'export'"):
        uadlib.__getattr__("export")  # the facade itself holds no 'export': that name is the subpackage's
    with pytest.raises(AttributeError, match="'nope'"):
        _ = uadlib.nope


def test_export_model_does_not_shadow_the_export_subpackage():
    import uadlib.export

    assert isinstance(uadlib.export, types.ModuleType) and uadlib.export.__name__ == "uadlib.export"
    assert uadlib.export_model is uadlib.export.export_detector


@pytest.fixture(scope="module")
def tiny_cfg(tmp_path_factory) -> dict:
    from uadlib.data.synth import make_uad_dataset

    root = tmp_path_factory.mktemp("facade")
    data = make_uad_dataset(root / "uad", n_train=4, n_val=2, imgsz=64, seed=0, merge_classes=True)
    return {
        "model": _engine.tiny_model_config(),
        "data": str(data),
        "imgsz": 64,
        "epochs": 1,
        "batch": 2,
        "nbs": 2,
        "workers": 0,
        "project": str(root / "runs"),
        "progress": False,
        "plots": False,
        "close_mosaic": 0,
    }


def test_train_returns_the_run_and_its_final_metrics(tiny_cfg, capsys):
    from uadlib.engine.run_results import TrainResults

    results = uadlib.train(tiny_cfg)  # verbose: the trainer's final validation of best.pt writes metrics.json
    capsys.readouterr()
    assert isinstance(results, TrainResults) and results.save_dir.is_dir() and results.epochs == 1
    assert results.best == results.save_dir / "weights" / "best.pt" and results.best.is_file()
    assert results.last == results.save_dir / "weights" / "last.pt" and results.last.is_file()
    saved = json.loads((results.save_dir / "metrics.json").read_text())
    assert results.metrics is not None and results.metrics.to_dict() == saved and results.metrics.n_images == 2
    assert TrainResults.from_run(results.save_dir) == results


def test_a_quiet_run_evaluates_best_pt_for_its_metrics(tiny_cfg):
    from uadlib.models import read_checkpoint

    results = uadlib.train(tiny_cfg, verbose=False)  # the trainer writes no metrics.json then
    assert not (results.save_dir / "metrics.json").exists()  # nor does the evaluation of best.pt
    assert results.metrics is not None and results.metrics.n_images == 2 and results.best is not None
    recorded = read_checkpoint(results.best)["metrics"]  # the epoch's validation of the same weights
    assert results.metrics.map50_95 == pytest.approx(recorded["map50_95"])
    assert results.metrics.fitness == pytest.approx(recorded["fitness"])


def test_train_without_validation_has_no_metrics(tiny_cfg):
    results = uadlib.train(tiny_cfg, verbose=False, val=False)
    assert results.metrics is None and results.last is not None and results.epochs == 1
    assert "1 epoch" in results.summary() and "mAP50" not in results.summary()


def test_uad_train_ends_with_the_results_summary(tiny_cfg, tmp_path, capsys):
    import yaml

    from uadlib.cli.train import main
    from uadlib.engine.run_results import ValResults

    recipe = tmp_path / "tiny.yaml"
    recipe.write_text(yaml.safe_dump({**tiny_cfg, "project": str(tmp_path / "runs")}))
    assert main([str(recipe)]) == 0
    lines = capsys.readouterr().out.splitlines()
    run = tmp_path / "runs" / "exp"
    m = ValResults.read(run)
    assert lines[-2:] == [
        f"1 epoch; best.pt: mAP50 {m.map50:.4f}, mAP50-95 {m.map50_95:.4f}",
        f"results saved to {run}",
    ]
