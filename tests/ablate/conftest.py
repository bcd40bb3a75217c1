"""Shared fixtures of the ablation tests: a tiny synthetic set and a micro recipe writer."""

from pathlib import Path

import pytest
import yaml

from uadlib.data.synth import make_uad_dataset

TINY = {"scales": {"t": [0.33, 0.0625, 1024]}, "scale": "t"}  # yolov8 at 8-64 channels: fractions of a second a step


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory) -> Path:
    """8 training and 4 validation 64-px synthetic scenes, one class."""
    root = tmp_path_factory.mktemp("ablate_data")
    return make_uad_dataset(root / "uad", n_train=8, n_val=4, imgsz=64, seed=0, merge_classes=True)


def micro_recipe(data: Path, arms: list[dict], seeds=(0,), **extra) -> dict:
    """A recipe of tiny arms: one epoch at 64 px, counted and timed at 64 px with two runs."""
    recipe = {
        "name": "micro",
        "title": "Micro ablation",
        "paper_data": "uad-obstacle.yaml",
        "train": {
            "data": str(data),
            "imgsz": 64,
            "epochs": 1,
            "batch": 4,
            "nbs": 4,
            "workers": 0,
            "warmup_epochs": 0,
            "close_mosaic": 0,
            **TINY,
        },
        "seeds": list(seeds),
        "profile": {"gflops_imgsz": 64, "latency_imgsz": 64, "runs": 2, "warmup": 1},
        "quick": {"epochs": 1, "imgsz": 64},
        "arms": arms,
    }
    recipe.update(extra)
    return recipe


def write_recipe(folder: Path, recipe: dict, name: str = "micro.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(recipe, sort_keys=False))
    return path


def kill_in_epoch(monkeypatch, epoch: int) -> None:
    """Make training raise KeyboardInterrupt as epoch ``epoch`` (0-based) starts, as a kill would; the
    epochs before it are saved. ``monkeypatch.undo()`` (or the test's end) lifts it."""
    from uadlib.engine import loop

    original = loop.EpochLoop.run

    def killed(self, n):
        if n == epoch:
            raise KeyboardInterrupt
        return original(self, n)

    monkeypatch.setattr(loop.EpochLoop, "run", killed)
