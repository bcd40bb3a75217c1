"""uad-track-train: a short run writes the run folder (checkpoints, logs, reward plot, ONNX, evaluation);
bad flags, configs and run folders get one line and exit status 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from uadlib.cli.track_train import main
from uadlib.engine.action import run as action_run

TINY = """\
net: {patch_size: 64, channels: [8, 8, 8], fc: 16, history: 3}
batches: 1
batch_frames: 2
per_frame: 8
rl_frames: 1
rl_per_frame: 4
max_actions: 4
"""


class _Seq:
    def __init__(self, seed: int, n: int = 6):
        rng = np.random.default_rng(seed)
        self.frames = np.repeat(rng.integers(0, 80, (1, 60, 80, 3)).astype(np.uint8), n, 0)
        self.boxes = np.zeros((n, 4), np.float32)
        for k in range(n):
            x, y = 20 + 2 * k, 20
            self.frames[k, y : y + 16, x : x + 20] = 230
            self.boxes[k] = [x, y, x + 20, y + 16]
        self.distances = np.linspace(3, 8, n).astype(np.float32)


@pytest.fixture
def toy_data(monkeypatch):
    """Stand-in sequences instead of rendered pursuit sequences (the renderer takes minutes)."""
    monkeypatch.setattr(action_run, "load_training_sequences", lambda cfg, log: ([_Seq(0)], [_Seq(1)]))


def _one_line_exit_2(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("uad-track-train: ") and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--epochs", "-1"], "--epochs"),
        (["--episodes", "many"], "--episodes"),
        (["--sequences", "0"], "--sequences"),
        (["no_such.yaml"], "no such config file"),
    ],
)
def test_bad_flags_and_files_are_one_line(capsys, tmp_path, argv, says):
    with pytest.raises(SystemExit) as e:
        raise SystemExit(main(argv))
    assert e.value.code == 2
    assert says in capsys.readouterr().err


def test_bad_config_values_and_missing_runs_are_one_line(capsys, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("epochs: 2\nlearning_rate: 0.1\n")
    assert "unknown key 'learning_rate'" in _one_line_exit_2(capsys, [str(cfg), "--project", str(tmp_path)])
    cfg.write_text("net: {patch_size: 32}\n")
    assert "too small" in _one_line_exit_2(capsys, [str(cfg), "--project", str(tmp_path)])
    assert "no such checkpoint" in _one_line_exit_2(capsys, ["--resume", str(tmp_path / "none")])


@pytest.mark.slow
def test_a_short_run_writes_the_run_folder_and_resumes(capsys, tmp_path, toy_data):
    torch.set_num_threads(1)
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(TINY)
    argv = [str(cfg), "--epochs", "1", "--episodes", "4", "--project", str(tmp_path / "runs"), "--name", "t", "--quiet"]
    assert main(argv) == 0
    run = tmp_path / "runs" / "t"
    assert capsys.readouterr().out.strip().endswith(str(run))
    for name in ("weights/last.pt", "weights/best.pt", "weights/best.onnx", "results.csv", "rewards.csv", "reward.png"):
        assert (run / name).is_file(), name
    table = json.loads((run / "eval.json").read_text())
    assert set(table) == {"all", "near", "far"} and table["all"]["frames"] == 5
    assert set(table["all"]) >= {"mean_iou", "success50", "success70", "recall", "fps", "actions_per_frame"}
    # a second run with the same name gets a new folder; --resume lengthens the first one
    assert main(argv) == 0 and (tmp_path / "runs" / "t2").is_dir()
    assert main(["--resume", str(run), "--episodes", "8", "--quiet"]) == 0
    ckpt = torch.load(run / "weights" / "last.pt", weights_only=True)
    assert ckpt["train_state"]["episodes"] == 8 and len(ckpt["train_state"]["rewards"]) == 8
