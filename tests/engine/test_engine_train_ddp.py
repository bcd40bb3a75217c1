"""DistributedDataParallel through torchrun: two CPU processes with the gloo backend."""

import csv
import os
import signal
import subprocess
import sys

import pytest
import torch
import yaml

from uadlib.models.zoo import resolve_config


def run_group(cmd, cwd, env, timeout: float) -> subprocess.CompletedProcess:
    """Run ``cmd`` in a process group of its own; on a timeout kill the whole group (torchrun and every rank),
    so a hung rank can never outlive the test."""
    proc = subprocess.Popen(
        cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"torchrun did not exit within {timeout} s (process group killed):\n{out[-2000:]}{err[-2000:]}")
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def ddp_setup(tmp_path):
    """A tiny model, data set and recipe for two gloo ranks; returns the torchrun command and environment."""
    model, _ = resolve_config("yolov8.yaml")
    model["scales"] = {"t": [0.33, 0.0625, 1024]}
    model["scale"] = "t"
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(model))
    # the synthetic set does not exist yet: rank 0 generates it while rank 1 waits at the barrier
    data = {
        "path": str(tmp_path / "synth"),
        "train": "images/train",
        "val": "images/val",
        "names": ["obstacle"],
        "synth": {"kind": "uad", "n_train": 8, "n_val": 4, "imgsz": 64, "seed": 0, "merge_classes": True},
    }
    (tmp_path / "data.yaml").write_text(yaml.safe_dump(data))
    recipe = {
        "model": str(tmp_path / "tiny.yaml"),
        "data": str(tmp_path / "data.yaml"),
        "imgsz": 64,
        "epochs": 1,
        "batch": 4,
        "nbs": 4,
        "workers": 0,
        "project": str(tmp_path / "runs"),
        "name": "ddp",
        "progress": False,
        "plots": False,
        "warmup_epochs": 0,
    }
    (tmp_path / "recipe.yaml").write_text(yaml.safe_dump(recipe))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        "-m",
        "uadlib.cli.train",
        str(tmp_path / "recipe.yaml"),
    ], env


@pytest.mark.slow  # two torchrun processes: about 11 s
def test_torchrun_two_processes_gloo(tmp_path):
    cmd, env = ddp_setup(tmp_path)
    proc = run_group(cmd, tmp_path, env, timeout=180)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    run = tmp_path / "runs" / "ddp"
    assert proc.stdout.count("results saved to") == 1  # rank 0 alone reports, logs and saves
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["ddp"]
    with open(run / "results.csv", newline="") as f:
        log = list(csv.DictReader(f))
    assert len(log) == 1 and all(float(log[0][k]) > 0 for k in ("train/box_loss", "train/cls_loss", "train/dfl_loss"))
    st = torch.load(run / "weights" / "last.pt", weights_only=True)["train_state"]
    assert st["world_size"] == 2 and len(st["rng"]) == 2
    # 8 images sharded over 2 ranks, 2 per rank and batch: 2 optimizer steps (4 if each rank saw every image)
    assert st["ema"]["updates"] == 2
    assert not any(k.startswith("module.") for k in st["model"])  # saved unwrapped


@pytest.mark.slow
def test_torchrun_exits_cleanly_twenty_times_in_a_row(tmp_path):
    """Every rank tears the process group down before exit: no run of twenty hangs at interpreter exit."""
    for i in range(20):
        folder = tmp_path / f"run{i}"
        folder.mkdir()
        cmd, env = ddp_setup(folder)
        proc = run_group(cmd, folder, env, timeout=120)
        assert proc.returncode == 0, f"run {i}: " + proc.stdout[-2000:] + proc.stderr[-2000:]
