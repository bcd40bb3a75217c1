"""The output side of the training commands (uad-train, uad-track-train, uad-ablate): a ``project`` that
is a plain file, an immutable folder or a full disk ends in one line with exit status 2 before any
training; a disk that fills during a checkpoint ends the same way and keeps the previous checkpoint;
``uad-ablate`` refuses a ``--name`` that leaves ``--project`` and a device that does not exist once,
before any arm; ``weights=`` never passes on torch's advice to load with ``weights_only=False``.

The commands run in-process (``main([...])``); tiny models, 64 px, one or two epochs.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from uadlib.cli.ablate import main as ablate_main
from uadlib.cli.track_train import main as track_train_main
from uadlib.cli.train import main as train_main
from uadlib.engine import trainer as trainer_module
from uadlib.engine.action import run as action_run
from uadlib.models.checkpoint import read_checkpoint

from .conftest import train_args as tiny_train_args
from .faults import file_in_way, fill, full_disk, immutable_dir, temp_files, tmpfs


def fill_up(folder: Path) -> None:
    """:func:`faults.fill`, then the last KiB too: not even a small checkpoint fits."""
    fill(folder)
    with open(folder / ".filler-rest", "wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 4096)
        except OSError:
            pass


def one_line(capsys, prog: str) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1 and err.startswith(f"{prog}: "), err
    return err


# -- uad-train ---------------------------------------------------------------------------------------------------


def train_args(project: Path, model: Path, data: Path, *extra: str) -> list[str]:
    return tiny_train_args(project, model, data, "val=false", *extra)


def no_data_loaded(monkeypatch) -> None:
    """Fail the test if the trainer gets as far as reading the dataset: the check must come first."""

    def refuse(*a, **k):
        raise AssertionError("the dataset was read before the output folder was checked")

    monkeypatch.setattr(trainer_module, "resolve_dataset", refuse)


def test_uad_train_project_that_is_a_file(tmp_path, tiny_yaml, uad_1cls, capsys, monkeypatch):
    project = file_in_way(tmp_path)
    no_data_loaded(monkeypatch)
    assert train_main(train_args(project, tiny_yaml, uad_1cls)) == 2
    assert str(project) in one_line(capsys, "uad-train") and project.read_text() == "x"


def test_uad_train_project_that_is_immutable(tmp_path, tiny_yaml, uad_1cls, capsys, monkeypatch):
    no_data_loaded(monkeypatch)
    with immutable_dir(tmp_path / "ro") as project:
        assert train_main(train_args(project, tiny_yaml, uad_1cls)) == 2
        assert list(project.iterdir()) == []
    assert "cannot create files" in one_line(capsys, "uad-train")


def test_uad_train_project_on_a_full_disk(tmp_path, tiny_yaml, uad_1cls, capsys, monkeypatch):
    no_data_loaded(monkeypatch)
    with full_disk(tmp_path / "disk") as project:
        assert train_main(train_args(project / "runs", tiny_yaml, uad_1cls)) == 2
        assert not (project / "runs").exists()
    assert str(project) in one_line(capsys, "uad-train")


def test_uad_train_name_that_leaves_the_project(tmp_path, tiny_yaml, uad_1cls, capsys, monkeypatch):
    no_data_loaded(monkeypatch)
    assert train_main(train_args(tmp_path / "runs", tiny_yaml, uad_1cls, "name=../../escaped")) == 2
    assert "run name" in one_line(capsys, "uad-train")
    assert not (tmp_path.parent / "escaped").exists() and not any((tmp_path / "runs").glob("*"))


@pytest.mark.slow  # two epochs; the same trainer path is in the default run through uad-ablate's test
def test_a_disk_that_fills_during_a_checkpoint_keeps_the_previous_one(
    tmp_path, tiny_yaml, uad_1cls, capsys, monkeypatch
):
    real_save, calls = trainer_module.atomic_save, []

    def fill_then_save(obj, path):  # the disk fills up between epoch 1's checkpoint and epoch 2's
        calls.append(path)
        if len(calls) == 2:
            fill_up(Path(path).parents[3])
        return real_save(obj, path)

    monkeypatch.setattr(trainer_module, "atomic_save", fill_then_save)
    with tmpfs(tmp_path / "disk", 16384) as disk:
        rc = train_main(train_args(disk / "runs", tiny_yaml, uad_1cls, "epochs=2", "name=r"))
        err = one_line(capsys, "uad-train")
        weights = disk / "runs" / "r" / "weights"
        assert rc == 2 and f"{weights / 'last.pt'}: No space left on device" in err, err
        assert read_checkpoint(weights / "last.pt")["epoch"] == 0  # epoch 1's, whole
        assert not temp_files(weights)  # the failed write left no half file


def test_weights_that_are_not_plain_data_never_advise_weights_only_false(tmp_path, tiny_yaml, uad_1cls, capsys):
    bad = tmp_path / "evil.pt"
    with open(bad, "wb") as f:
        pickle.dump(
            {"model": np.random.default_rng(0)}, f, protocol=2
        )  # a pickled object: weights-only loading refuses it
    torch_bad = tmp_path / "module.pt"
    torch.save({"model": torch.nn.Linear(2, 2)}, torch_bad)
    for path in (bad, torch_bad):
        assert train_main(train_args(tmp_path / "runs", tiny_yaml, uad_1cls, f"weights={path}")) == 2
        err = one_line(capsys, "uad-train")
        assert str(path) in err and "key 'weights'" in err and "not only tensors and plain data" in err, err
        assert "weights_only=False" not in err and "can still be loaded" not in err  # torch's advice: not passed on


# -- uad-track-train ---------------------------------------------------------------------------------------------

TINY_ACTION = {
    "net": {"patch_size": 64, "channels": [8, 8, 8], "fc": 16, "history": 3},
    "batches": 1,
    "batch_frames": 2,
    "per_frame": 8,
    "rl_frames": 1,
    "rl_per_frame": 4,
    "max_actions": 4,
    "epochs": 1,
    "episodes": 0,
    "export": False,
}


@pytest.fixture
def action_config(tmp_path, monkeypatch) -> Path:
    def refuse(cfg, log):
        raise AssertionError("sequences were loaded before the output folder was checked")

    monkeypatch.setattr(action_run, "load_training_sequences", refuse)
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY_ACTION))
    return path


def test_uad_track_train_project_that_is_a_file(tmp_path, action_config, capsys):
    project = file_in_way(tmp_path)
    assert track_train_main([str(action_config), "--project", str(project), "--quiet"]) == 2
    assert str(project) in one_line(capsys, "uad-track-train") and project.read_text() == "x"


def test_uad_track_train_project_that_is_immutable(tmp_path, action_config, capsys):
    with immutable_dir(tmp_path / "ro") as project:
        assert track_train_main([str(action_config), "--project", str(project), "--quiet"]) == 2
        assert list(project.iterdir()) == []
    assert "cannot create files" in one_line(capsys, "uad-track-train")


def test_uad_track_train_project_on_a_full_disk(tmp_path, action_config, capsys):
    with full_disk(tmp_path / "disk") as disk:
        assert track_train_main([str(action_config), "--project", str(disk / "runs"), "--quiet"]) == 2
        assert not (disk / "runs").exists()
    assert "full" in one_line(capsys, "uad-track-train")


def test_uad_track_train_name_that_leaves_the_project(tmp_path, action_config, capsys):
    argv = [str(action_config), "--project", str(tmp_path / "runs"), "--name", "../../x", "--quiet"]
    assert track_train_main(argv) == 2
    assert "run name" in one_line(capsys, "uad-track-train") and not (tmp_path.parent / "x").exists()


def test_uad_track_train_on_data_without_a_sequence_leaves_no_folder(tmp_path, capsys):
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY_ACTION))
    (tmp_path / "empty").mkdir()
    argv = [str(config), "--data", str(tmp_path / "empty"), "--project", str(tmp_path / "runs"), "--quiet"]
    assert track_train_main(argv) == 2
    assert "holds no sequence" in one_line(capsys, "uad-track-train")
    assert list((tmp_path / "runs").iterdir()) == []  # the folder made for the run is gone again


def test_uad_track_train_disk_that_fills_during_a_checkpoint_keeps_the_previous_one(tmp_path, capsys, monkeypatch):
    from uadlib.worlds.pursuit.sequences import PursuitSequence

    frames = np.full((6, 60, 80, 3), 60, np.uint8)
    boxes = np.array([[20 + 2 * k, 20, 40 + 2 * k, 36] for k in range(6)], np.float32)
    seq = PursuitSequence(frames, boxes, np.linspace(3, 8, 6).astype(np.float32), "s")
    monkeypatch.setattr(action_run, "load_training_sequences", lambda cfg, log: ([seq], []))
    real_save, calls = action_run.atomic_save, []

    def fill_then_save(obj, path):  # epoch 1 writes best.pt and last.pt; the disk fills before epoch 2's
        calls.append(path)
        if len(calls) == 3:
            fill_up(Path(path).parents[3])
        return real_save(obj, path)

    monkeypatch.setattr(action_run, "atomic_save", fill_then_save)
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump({**TINY_ACTION, "epochs": 3}))
    with tmpfs(tmp_path / "disk", 16384) as disk:
        assert track_train_main([str(config), "--project", str(disk / "runs"), "--quiet"]) == 2
        err = one_line(capsys, "uad-track-train")
        weights = disk / "runs" / "exp" / "weights"
        assert "No space left on device" in err and str(weights) in err, err
        from uadlib.engine.action.checkpoint import read_action_checkpoint

        assert read_action_checkpoint(weights / "last.pt")["train_state"]["epoch"] == 1  # epoch 1's, whole
        assert not temp_files(weights)


# -- uad-ablate --------------------------------------------------------------------------------------------------


@pytest.fixture
def recipe(tmp_path, uad_1cls, monkeypatch) -> Path:
    from uadlib.ablate import arm as arm_module

    def refuse(*a, **k):
        raise AssertionError("an arm started although the run was refused")

    monkeypatch.setattr(arm_module, "run_seed", refuse)
    spec = {
        "name": "micro",
        "train": {"data": str(uad_1cls), "imgsz": 64, "epochs": 1, "batch": 2, "nbs": 2, "workers": 0},
        "seeds": [0],
        "arms": [{"name": "a", "model": "yolov8n.yaml"}, {"name": "b", "model": "yolov8n.yaml"}],
    }
    path = tmp_path / "micro.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def test_uad_ablate_project_that_is_a_file(tmp_path, recipe, capsys):
    project = file_in_way(tmp_path)
    assert ablate_main([str(recipe), "--project", str(project)]) == 2
    assert str(project) in one_line(capsys, "uad-ablate") and project.read_text() == "x"


def test_uad_ablate_project_that_is_immutable(tmp_path, recipe, capsys):
    with immutable_dir(tmp_path / "ro") as project:
        assert ablate_main([str(recipe), "--project", str(project)]) == 2
        assert list(project.iterdir()) == []
    assert "cannot create files" in one_line(capsys, "uad-ablate")


def test_uad_ablate_project_on_a_full_disk(tmp_path, recipe, capsys):
    with full_disk(tmp_path / "disk") as disk:
        assert ablate_main([str(recipe), "--project", str(disk / "runs")]) == 2
        assert not (disk / "runs").exists()
    assert "full" in one_line(capsys, "uad-ablate")


def test_uad_ablate_name_that_leaves_the_project(tmp_path, recipe, capsys):
    project = tmp_path / "a" / "b"
    assert ablate_main([str(recipe), "--project", str(project), "--name", "../../x"]) == 2
    assert "run name" in one_line(capsys, "uad-ablate")
    assert not (tmp_path / "x").exists() and not project.exists()


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_uad_ablate_device_that_does_not_exist_is_refused_once_before_any_arm(tmp_path, recipe, capsys, jobs):
    device = f"cuda:{torch.cuda.device_count() + 7}"
    assert ablate_main([str(recipe), "--project", str(tmp_path / "runs"), "--device", device, "--jobs", jobs]) == 2
    assert "--device" in one_line(capsys, "uad-ablate")
    assert not (tmp_path / "runs").exists()  # no results folder, no arm


def test_uad_ablate_device_key_of_the_recipe_is_checked_the_same_way(tmp_path, recipe, capsys):
    device = f"cuda:{torch.cuda.device_count() + 7}"
    assert ablate_main([str(recipe), "--project", str(tmp_path / "runs"), "--set", f"device={device}"]) == 2
    assert "key 'device'" in one_line(capsys, "uad-ablate") and not (tmp_path / "runs").exists()


def test_uad_ablate_disk_that_fills_during_an_arm_stops_the_recipe_in_one_line(tmp_path, uad_1cls, capsys, monkeypatch):
    real_save, calls = trainer_module.atomic_save, []

    def fill_then_save(obj, path):  # the first arm's second checkpoint finds the disk full
        calls.append(path)
        if len(calls) == 2:
            fill_up(Path(path).parents[6])
        return real_save(obj, path)

    monkeypatch.setattr(trainer_module, "atomic_save", fill_then_save)
    train = {"data": str(uad_1cls), "imgsz": 64, "epochs": 2, "batch": 2, "nbs": 2, "workers": 0, "val": False}
    train.update(warmup_epochs=0, close_mosaic=0, scales={"t": [0.33, 0.0625, 1024]}, scale="t")
    arms = [{"name": "a", "model": "yolov8n.yaml"}, {"name": "b", "model": "yolov8n.yaml"}]
    recipe = tmp_path / "micro.yaml"
    recipe.write_text(yaml.safe_dump({"name": "micro", "train": train, "seeds": [0], "arms": arms}, sort_keys=False))
    with tmpfs(tmp_path / "disk", 16384) as disk:
        assert ablate_main([str(recipe), "--project", str(disk / "runs")]) == 2
        err = one_line(capsys, "uad-ablate")
        arms_dir = disk / "runs" / "micro" / "arms"
        assert "No space left on device" in err and str(arms_dir / "a") in err, err
        assert read_checkpoint(arms_dir / "a" / "seed0" / "weights" / "last.pt")["epoch"] == 0  # epoch 1's, whole
        assert not (arms_dir / "b").exists()  # the other arm, which would fail alike, never started


# -- one owner per folder: a folder held by another run (its RunLock) ---------------------------------------------


def test_uad_track_train_on_a_folder_in_use_is_refused_naming_the_owner(tmp_path, action_config, capsys):
    from uadlib.core.files import RunLock

    (tmp_path / "runs" / "exp").mkdir(parents=True)
    (tmp_path / "runs" / "exp" / "kept.txt").write_text("the other run's file")
    with RunLock(tmp_path / "runs" / "exp"):  # flock conflicts across open files, in one process too
        argv = [str(action_config), "--project", str(tmp_path / "runs"), "--name", "exp", "--exist-ok", "--quiet"]
        assert track_train_main(argv) == 2
    line = one_line(capsys, "uad-track-train")
    assert "in use by another run" in line and f"pid {os.getpid()}" in line
    assert (tmp_path / "runs" / "exp" / "kept.txt").read_text() == "the other run's file"


def test_uad_ablate_skips_an_arm_another_process_runs_and_says_so(tmp_path, recipe, capsys, caplog):
    """Arms are shared, not refused: two uad-ablate processes on one recipe split its arms between them (a
    SLURM array does so on purpose), so an arm whose lock another process holds is left to it and named."""
    from uadlib.core.files import RunLock

    arm = tmp_path / "runs" / "micro" / "arms" / "a"
    arm.mkdir(parents=True)
    with RunLock(arm):
        status = ablate_main([str(recipe), "--project", str(tmp_path / "runs"), "--arm", "a"])
    captured = capsys.readouterr()
    text = captured.out + captured.err + caplog.text
    assert status == 0 and "Traceback" not in captured.err
    assert "arm a busy" in text and f"in use by another run (pid {os.getpid()})" in text
    assert not (arm / "status.json").exists()  # the owner's folder is left as it was
