"""Training callbacks: every event in order with its arguments, stopping early, a failing callback, bad names."""

import csv
import sys

import pytest
import torch

from uadlib.cli.train import main as cli_main
from uadlib.engine.callbacks import EVENTS, CallbackError, Callbacks
from uadlib.engine.trainer import Trainer, train
from uadlib.models import read_checkpoint

from .conftest import tiny_model_config as tiny_model


def base_cfg(dataset, tmp_path, **kw):
    cfg = {
        "model": tiny_model(),
        "data": str(dataset),
        "imgsz": 64,
        "epochs": 2,
        "batch": 4,
        "nbs": 4,
        "workers": 0,
        "project": str(tmp_path / "runs"),
        "progress": False,
        "verbose": False,
        "plots": False,
        "warmup_epochs": 0.05,
        "mosaic": 0.0,
    }
    cfg.update(kw)
    return cfg


def rows(run):
    with open(run / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


class Recorder:
    """Records every event with its arguments (the trainer first, checked to be the same object)."""

    def __init__(self):
        self.calls = []
        self.trainer = None

    def callbacks(self):
        return {event: self._for(event) for event in EVENTS}

    def _for(self, event):
        def record(trainer, *args):
            assert self.trainer is None or trainer is self.trainer
            self.trainer = trainer
            self.calls.append((event, args))

        return record

    def events(self, name):
        return [args for event, args in self.calls if event == name]


def test_every_event_in_order_with_its_arguments(uad_1cls, tmp_path):
    rec = Recorder()
    run = train(base_cfg(uad_1cls, tmp_path), callbacks=rec.callbacks())
    order = [e for e, _ in rec.calls if e != "on_batch_end"]
    epoch = ["on_epoch_start", "on_checkpoint", "on_epoch_end"]
    assert order == ["on_train_start", *epoch, *epoch, "on_fit_end"]
    assert [a for a in rec.events("on_epoch_start")] == [(0,), (1,)]
    # 8 images, batch 4: two batches per epoch, their loss items as device tensors (box, cls, dfl)
    batches = rec.events("on_batch_end")
    assert [(e, b) for e, b, _ in batches] == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert all(isinstance(t, torch.Tensor) and t.shape == (3,) for _, _, t in batches)
    assert [(p, e) for p, e in rec.events("on_checkpoint")] == [
        (run / "weights" / "last.pt", 1),
        (run / "weights" / "last.pt", 2),
    ]
    infos = [a[0] for a in rec.events("on_epoch_end")]
    log = rows(run)
    assert [i["epoch"] for i in infos] == [1, 2] and all(i["epochs"] == 2 for i in infos)
    for info, row in zip(infos, log):
        assert info["losses"]["box_loss"] == pytest.approx(float(row["train/box_loss"]), rel=1e-5)
        assert info["metrics"]["mAP50"] == pytest.approx(float(row["metrics/mAP50"]), rel=1e-5, abs=1e-9)
        assert info["lr"]["pg0"] == pytest.approx(float(row["lr/pg0"]), rel=1e-5)
        assert info["seconds"] >= float(row["time"]) - 1e-3 > 0  # the checkpoint's time too (row: 3 decimals)
        assert set(info["row"]) == set(row)
    assert rec.events("on_fit_end") == [(run,)]
    assert rec.events("on_exception") == []


def test_a_callback_stops_the_run_after_the_epoch(uad_1cls, tmp_path):
    def stop_after_first(trainer, info):
        trainer.stop = info["epoch"] >= 1

    tr = Trainer(base_cfg(uad_1cls, tmp_path, epochs=3, val=False))
    tr.add_callback("on_epoch_end", stop_after_first)
    run = tr.fit()
    assert [int(r["epoch"]) for r in rows(run)] == [1]
    assert read_checkpoint(run / "weights" / "last.pt")["epoch"] == 0  # the stopping epoch was saved


def test_a_raising_callback_stops_cleanly_in_one_line(uad_1cls, tmp_path):
    seen = []

    def boom(trainer, info):
        if info["epoch"] == 2:
            raise KeyError("no such column")

    callbacks = {"on_epoch_end": [lambda t, info: None, boom], "on_exception": lambda t, e: seen.append(e)}
    with pytest.raises(CallbackError) as caught:
        train(base_cfg(uad_1cls, tmp_path, epochs=3, val=False), callbacks=callbacks)
    text = str(caught.value)
    assert "\n" not in text
    assert text.startswith("callback test_a_raising_callback_stops_cleanly_in_one_line.<locals>.boom on on_epoch_end ")
    assert "failed: KeyError: 'no such column'" in text and "last.pt holds the weights" in text
    assert seen == [caught.value]  # on_exception saw the error that propagates
    run = tmp_path / "runs" / "exp"
    assert read_checkpoint(run / "weights" / "last.pt")["epoch"] == 1  # epoch 2 was saved before its callbacks
    assert [int(r["epoch"]) for r in rows(run)] == [1, 2]


def test_uad_train_prints_a_failing_callback_in_one_line(uad_1cls, tmp_path, monkeypatch, capsys):
    import uadlib.engine.trainer as trainer_module

    class Failing(Trainer):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            self.add_callback("on_train_start", lambda t: 1 / 0)

    monkeypatch.setattr(trainer_module, "Trainer", Failing)
    cfg = base_cfg(uad_1cls, tmp_path, epochs=1, val=False)
    items = [f"{k}={v}" for k, v in cfg.items() if k != "model"] + ["model=yolov8n.yaml", "imgsz=64"]
    rc = cli_main(items)
    err = capsys.readouterr().err.strip()
    assert rc == 1, err
    assert len(err.splitlines()) == 1 and "on on_train_start failed: ZeroDivisionError" in err


def test_unknown_events_and_non_callables_are_one_line_errors():
    with pytest.raises(ValueError, match=r"unknown callback event 'on_epoch_ends'; did you mean 'on_epoch_end'"):
        Callbacks({"on_epoch_ends": print})
    tr = Trainer({"epochs": 1})
    with pytest.raises(ValueError, match=r"unknown callback event 'later'; events: on_train_start, on_epoch_start, "):
        tr.add_callback("later", print)
    with pytest.raises(ValueError, match="must be callable, got int"):
        tr.add_callback("on_fit_end", 3)


DDP_SCRIPT = """
import os, sys
from pathlib import Path
from uadlib.engine import Trainer

def record(trainer, info):
    rank = os.environ["RANK"]
    with open(Path(trainer.run_dir) / f"seen-rank{rank}.txt", "a") as f:
        f.write(f"{info['epoch']}\\n")
    trainer.stop = info["epoch"] >= 1

Trainer(sys.argv[1], {"epochs": 3}, callbacks={"on_epoch_end": record}).fit()
"""


@pytest.mark.slow  # torchrun with two gloo ranks: about 40 s
def test_under_ddp_rank_0_runs_the_callbacks_and_its_stop_reaches_every_rank(tmp_path):
    from .test_engine_train_ddp import ddp_setup, run_group

    cmd, env = ddp_setup(tmp_path)
    (tmp_path / "script.py").write_text(DDP_SCRIPT)
    cmd = [*cmd[: cmd.index("-m", 3)], str(tmp_path / "script.py"), cmd[-1]]
    assert cmd[0] == sys.executable
    proc = run_group(cmd, tmp_path, env, timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    run = tmp_path / "runs" / "ddp"
    assert (run / "seen-rank0.txt").read_text().split() == ["1"]
    assert not (run / "seen-rank1.txt").exists()
    assert [int(r["epoch"]) for r in rows(run)] == [1]  # every rank stopped after epoch 1 of 3
