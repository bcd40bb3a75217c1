"""Provenance: checkpoints record the uadlib and torch versions, the git commit and a portable dataset
reference; old checkpoints without it still load and resume; the release form holds no absolute path."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import torch

from uadlib.core.provenance import (
    absolute_paths,
    git_record,
    is_absolute_path,
    portable,
    portable_path,
    provenance,
    uadlib_version,
)
from uadlib.core.resources import shipped_dir
from uadlib.engine import resume, train
from uadlib.engine.checkpoints import portable_checkpoint, ship_checkpoint
from uadlib.models import load_model, read_checkpoint
from uadlib.models.checkpoint import atomic_save

from .conftest import tiny_model_config


def _git(repo: Path, *args: str) -> str:
    cmd = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false", *args]
    return subprocess.run(cmd, cwd=repo, check=True, capture_output=True, text=True).stdout.strip()


@pytest.fixture
def repo(tmp_path) -> Path:
    """A fresh git repository with one commit (outside the library's own checkout)."""
    root = tmp_path / "repo"
    root.mkdir()
    _git(root, "init", "-q")
    (root / "notes.txt").write_text("a\n")
    _git(root, "add", "notes.txt")
    _git(root, "commit", "-q", "-m", "first")
    return root


def test_git_record_inside_and_outside_a_repository(repo, tmp_path):
    head = _git(repo, "rev-parse", "HEAD")
    assert git_record(repo) == {"commit": head, "dirty": False}
    (repo / "notes.txt").write_text("b\n")
    assert git_record(repo) == {"commit": head, "dirty": True}
    outside = tmp_path / "plain"
    outside.mkdir()
    (outside / ".git").write_text("not a repository\n")  # git refuses it: no record, no exception
    assert git_record(outside) is None


def test_portable_paths():
    flight = Path(str(shipped_dir("data"))) / "synth-flight.yaml"
    assert portable_path(str(flight.resolve()), "/anywhere/run") == "synth-flight.yaml"
    assert portable_path("/home/u/data/set.yaml", "/home/u/runs/train/exp") == "../../../data/set.yaml"
    assert portable_path("/home/u/data/set.yaml") == "set.yaml"
    assert portable_path("C:\\Users\\u\\set.yaml") == "set.yaml"
    assert portable_path("data/set.yaml", "/x") == "data/set.yaml" and portable_path("synth.yaml") == "synth.yaml"
    assert [is_absolute_path(s) for s in ("/tmp/x", "C:\\x", "\\\\srv\\x", "~/x", "a/b", "1/32", "/", "")] == [
        True,
        True,
        True,
        False,
        False,
        False,
        False,
        False,
    ]
    record = {"a": ["/root/x.yaml", 3, ("ok", "/tmp/y")], "t": torch.zeros(2)}
    assert absolute_paths(record) == [".a[0]: /root/x.yaml", ".a[2][1]: /tmp/y"]
    clean = portable(record)
    assert absolute_paths(clean) == [] and clean["a"][0] == "x.yaml" and clean["t"] is record["t"]


def test_provenance_record(repo, monkeypatch):
    monkeypatch.chdir(repo)
    rec = provenance("/data/sets/mine.yaml", "/data/runs/exp")
    assert rec["uadlib"] == uadlib_version() and rec["uadlib"] not in ("", "unknown")
    assert rec["torch"].split("+")[0] == torch.__version__.split("+")[0]
    assert rec["git"]["commit"] == _git(repo, "rev-parse", "HEAD")
    assert rec["dataset"] == "../../sets/mine.yaml"
    assert "dataset" not in provenance()


def _cfg(data: Path, project: Path, **kw) -> dict:
    cfg = {
        "model": tiny_model_config(),
        "data": str(data),
        "imgsz": 64,
        "epochs": 1,
        "batch": 4,
        "nbs": 4,
        "workers": 0,
        "project": str(project),
        "progress": False,
        "verbose": False,
        "plots": False,
        "val": False,
        "warmup_epochs": 0.05,
        "close_mosaic": 0,
    }
    cfg.update(kw)
    return cfg


def test_training_checkpoints_record_provenance_and_old_ones_resume(uad_1cls, repo, tmp_path, monkeypatch):
    monkeypatch.chdir(repo)  # the run starts inside a git repository
    run = train(_cfg(uad_1cls, tmp_path / "runs"))
    ckpt = read_checkpoint(run / "weights" / "last.pt")
    prov = ckpt["provenance"]
    assert prov["git"]["commit"] == _git(repo, "rev-parse", "HEAD")
    assert prov["uadlib"] == uadlib_version() and prov["torch"] == torch.__version__
    assert not is_absolute_path(prov["dataset"]) and (run / prov["dataset"]).resolve() == Path(uad_1cls).resolve()

    # an old checkpoint (no provenance) still loads and resumes; the resumed run writes the record
    del ckpt["provenance"]
    ckpt["train_state"]["cfg"]["epochs"] = ckpt["train_args"]["epochs"] = 2
    atomic_save(ckpt, run / "weights" / "last.pt")
    assert load_model(run / "weights" / "last.pt").nc == 1
    assert resume(run) == run
    after = read_checkpoint(run / "weights" / "last.pt")
    assert after["epoch"] == 1 and after["provenance"]["dataset"] == prov["dataset"]

    # the release form: no absolute path anywhere, same tensors, provenance kept
    shipped = ship_checkpoint(run / "weights" / "last.pt", tmp_path / "release.pt", half=False, note="test")
    rel = read_checkpoint(shipped)
    assert absolute_paths({k: v for k, v in rel.items() if k != "model"}) == [] and "train_state" not in rel
    assert rel["train_args"]["data"] == prov["dataset"] and rel["provenance"]["note"] == "test"
    assert all(torch.equal(rel["model"][k], after["model"][k]) for k in after["model"])


def test_portable_checkpoint_adds_provenance_to_an_old_record():
    old = {
        "model_yaml": {},
        "model": {"w": torch.ones(2)},
        "train_args": {"data": "/home/u/sets/a.yaml", "project": "/home/u/runs", "weights": None},
        "dataset": {"yaml": "/home/u/sets/a.yaml", "data": "/home/u/sets/a.yaml", "nc": 1},
        "train_state": {"cfg": {"data": "/home/u/sets/a.yaml"}},
    }
    out = portable_checkpoint(old, "/home/u/runs/exp")
    assert out["train_args"] == {"data": "../../sets/a.yaml", "project": "..", "weights": None}
    assert out["dataset"]["yaml"] == "../../sets/a.yaml" and out["provenance"]["dataset"] == "../../sets/a.yaml"
    assert "train_state" not in out and out["model"]["w"] is old["model"]["w"]
    assert old["train_args"]["data"] == "/home/u/sets/a.yaml"  # the input is left as it was
