"""End-to-end training on tiny synthetic sets: run directory, checkpoints, exact resume, NaN guard, CLI."""

import csv

import pytest
import torch
import yaml

from uadlib.cli.train import main as cli_main
from uadlib.data.synth import make_landing_dataset, make_uad_dataset
from uadlib.engine import NonFiniteLossError, Trainer, resume, train
from uadlib.engine import loop as loop_module
from uadlib.models import load_model, read_checkpoint

from .conftest import tiny_model_config as tiny_model


@pytest.fixture(scope="module")
def data(uad_1cls):
    return uad_1cls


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
        "close_mosaic": 1,
    }
    cfg.update(kw)
    return cfg


def rows(run):
    with open(run / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_run_directory_and_checkpoints(data, tmp_path):
    run = train(base_cfg(data, tmp_path), plots=True)
    assert run == tmp_path / "runs" / "exp"
    assert {"args.yaml", "results.csv", "results.png", "weights"} <= {p.name for p in run.iterdir()}
    log = rows(run)
    assert [int(r["epoch"]) for r in log] == [1, 2]
    assert {
        "train/box_loss",
        "train/cls_loss",
        "train/dfl_loss",
        "metrics/mAP50",
        "metrics/mAP50-95",
        "lr/pg0",
        "lr/pg2",
        "time",
        "time/cpu",
    } <= set(log[0])
    assert all(0 < float(r["time/cpu"]) for r in log)
    ckpt = torch.load(run / "weights" / "last.pt", weights_only=True)  # plain data only
    st = ckpt["train_state"]
    assert ckpt["epoch"] == 1 and st["epoch"] == 1 and st["cfg"]["epochs"] == 2
    assert {"model", "optimizer", "ema", "scheduler", "rng", "best_fitness"} <= set(st)
    # 8 images, batch 4, accumulation 1: 2 optimizer steps per epoch, each one EMA update
    assert st["ema"]["updates"] == 4
    assert any(not torch.equal(ckpt["model"][k], st["model"][k]) for k in ckpt["model"])  # EMA != raw weights
    assert yaml.safe_load((run / "args.yaml").read_text())["imgsz"] == 64
    model = load_model(run / "weights" / "best.pt")
    assert model.names == ["obstacle"] and model.nc == 1
    assert train(base_cfg(data, tmp_path, epochs=1)) == tmp_path / "runs" / "exp2"  # incremented


def _interrupt_at(monkeypatch, epoch):
    run = loop_module.EpochLoop.run

    def interrupted(self, e):
        if e == epoch:
            raise KeyboardInterrupt  # a killed run: last.pt holds the epoch before
        return run(self, e)

    monkeypatch.setattr(loop_module.EpochLoop, "run", interrupted)


def test_resume_continues_exactly(data, tmp_path, monkeypatch):
    # mosaic, affine, HSV and flips on, warm-up across the interruption, EMA, momentum, close_mosaic at epoch 2
    cfg = base_cfg(data, tmp_path, epochs=2, batch=2, deterministic=True, val=True)
    straight = train(cfg, name="straight")
    with monkeypatch.context() as m:
        _interrupt_at(m, 1)
        with pytest.raises(KeyboardInterrupt):
            train(cfg, name="cut")
    cut = tmp_path / "runs" / "cut"
    assert read_checkpoint(cut / "weights" / "last.pt")["epoch"] == 0
    assert cli_main(["--resume", str(cut), "progress=false"]) == 0
    a = torch.load(straight / "weights" / "last.pt", weights_only=True)
    b = torch.load(cut / "weights" / "last.pt", weights_only=True)
    assert b["epoch"] == 1
    for key in a["model"]:
        torch.testing.assert_close(b["model"][key], a["model"][key], rtol=1e-6, atol=1e-7)
        torch.testing.assert_close(b["train_state"]["model"][key], a["train_state"]["model"][key], rtol=1e-6, atol=1e-7)
    assert b["train_state"]["ema"]["updates"] == a["train_state"]["ema"]["updates"]
    ra, rb = rows(straight), rows(cut)
    assert len(rb) == 2
    for col in ("train/box_loss", "train/cls_loss", "train/dfl_loss", "lr/pg0", "lr/pg2"):
        assert [float(r[col]) for r in rb] == pytest.approx([float(r[col]) for r in ra], rel=1e-5)


def test_resume_keeps_the_config(data, tmp_path):
    run = train(base_cfg(data, tmp_path, epochs=1, val=False))
    with pytest.raises(ValueError, match=r"only .* may be overridden, not \['lr0'\]"):
        Trainer.resume(run, {"lr0": 0.1})
    assert resume(run) == run  # already finished: nothing more to do, same directory
    assert len(rows(run)) == 1


def test_extra_epochs_train_at_the_final_rate_and_a_finished_run_given_more_continues_exactly(data, tmp_path):
    cfg = base_cfg(data, tmp_path, epochs=2, batch=2, deterministic=True, val=False, lrf=0.1, warmup_epochs=0)
    straight = train(cfg, name="straight", extra_epochs=2)
    log = rows(straight)
    assert [int(r["epoch"]) for r in log] == [1, 2, 3, 4]
    lr0 = cfg.get("lr0", 0.01)
    # the schedule's last epoch is above lr0 * lrf; both extra epochs sit at it
    assert float(log[1]["lr/pg0"]) > lr0 * 0.1
    assert [float(r["lr/pg0"]) for r in log[2:]] == pytest.approx([lr0 * 0.1] * 2, rel=1e-6)
    short = train(cfg, name="short")  # stops at its 2 epochs, then is given 2 more
    assert len(rows(short)) == 2
    assert resume(short, extra_epochs=2) == short
    a = torch.load(straight / "weights" / "last.pt", weights_only=True)
    b = torch.load(short / "weights" / "last.pt", weights_only=True)
    assert b["epoch"] == a["epoch"] == 3
    for key in a["model"]:
        torch.testing.assert_close(b["train_state"]["model"][key], a["train_state"]["model"][key], rtol=1e-6, atol=1e-7)
    for col in ("train/box_loss", "lr/pg0"):
        assert [float(r[col]) for r in rows(short)] == pytest.approx([float(r[col]) for r in log], rel=1e-5)


class _NanEvery:
    """Wraps the criterion; calls whose number is in ``bad`` return a NaN loss."""

    def __init__(self, crit, bad):
        self.crit, self.bad, self.calls = crit, bad, 0
        self.loss_names = crit.loss_names

    def __call__(self, out, batch):
        loss, items = self.crit(out, batch)
        self.calls += 1
        if self.bad(self.calls):
            loss = loss * float("nan")
        return loss, items


def test_non_finite_steps_are_skipped_and_never_saved(data, tmp_path):
    tr = Trainer(base_cfg(data, tmp_path, epochs=2, val=False, ema=False)).setup()
    start = {k: v.clone() for k, v in tr.model.named_parameters()}
    tr.criterion = _NanEvery(tr.criterion, lambda n: n <= 2)  # both steps of epoch 1
    with pytest.warns(RuntimeWarning, match="optimizer step skipped"):
        run = tr.fit()
    assert tr.guard.skipped == 2
    first = rows(run)[0]
    assert int(first["skipped_steps"]) == 2
    ckpt = torch.load(run / "weights" / "last.pt", weights_only=True)
    assert all(torch.isfinite(v).all() for v in ckpt["model"].values() if v.is_floating_point())
    # epoch 1 made no update: check it from a run cut after epoch 1 (the parameters equal the initial ones)
    tr2 = Trainer(base_cfg(data, tmp_path, epochs=1, val=False, ema=False, name="cut")).setup()
    init = {k: v.clone() for k, v in tr2.model.named_parameters()}
    for k in init:
        torch.testing.assert_close(init[k], start[k])  # same seed, same initialisation
    tr2.criterion = _NanEvery(tr2.criterion, lambda n: True)
    with pytest.warns(RuntimeWarning):
        tr2.fit()
    for k, v in tr2.model.named_parameters():
        assert torch.equal(v, init[k]), k


def test_persistent_non_finite_loss_aborts_with_a_clear_message(data, tmp_path):
    tr = Trainer(base_cfg(data, tmp_path, epochs=3, val=False, nan_abort=3)).setup()
    tr.criterion = _NanEvery(tr.criterion, lambda n: True)
    with pytest.warns(RuntimeWarning), pytest.raises(NonFiniteLossError, match="3 consecutive optimizer steps"):
        tr.fit()
    last = tr.run_dir / "weights" / "last.pt"
    assert read_checkpoint(last)["epoch"] == 0  # epoch 1 (two skipped steps) was saved, with finite weights


def test_early_stopping_and_best_by_fitness(data, tmp_path):
    tr = Trainer(base_cfg(data, tmp_path, epochs=6, patience=2)).setup()
    fitness = iter([0.3, 0.5, 0.4, 0.45, 0.9, 1.0])
    tr._validate = lambda: {"map50": 0.0, "map50_95": 0.0, "mp": 0.0, "mr": 0.0, "f1": 0.0, "fitness": next(fitness)}
    run = tr.fit()
    assert [float(r["metrics/fitness"]) for r in rows(run)] == [0.3, 0.5, 0.4, 0.45]  # 2 epochs without gain
    assert read_checkpoint(run / "weights" / "best.pt")["epoch"] == 1
    assert read_checkpoint(run / "weights" / "last.pt")["epoch"] == 3


def test_default_data_is_the_synthetic_uad_set(data, tmp_path, monkeypatch):
    import uadlib.data.synth as synth

    calls = []
    monkeypatch.setattr(synth, "default_dataset", lambda kind="uad", **kw: calls.append(kind) or data)
    tr = Trainer(base_cfg(data, tmp_path, data=None)).setup()
    assert calls == ["uad"] and tr.data["names"] == ["obstacle"]


def test_cli_overrides_and_errors(data, tmp_path, capsys):
    recipe = tmp_path / "recipe.yaml"
    cfg = base_cfg(data, tmp_path, epochs=1, val=False)
    recipe.write_text(yaml.safe_dump(cfg))
    assert cli_main([str(recipe), "name=cli", "lr0=2e-3", "optimizer=adamw"]) == 0
    args = yaml.safe_load((tmp_path / "runs" / "cli" / "args.yaml").read_text())
    assert args["lr0"] == 2e-3 and args["optimizer"] == "AdamW"
    assert cli_main([str(recipe), "epoch=3"]) == 2 and "did you mean 'epochs'" in capsys.readouterr().err
    assert cli_main(["--defaults"]) == 0 and "lr0: 0.01" in capsys.readouterr().out


@pytest.mark.parametrize("kind", ["obb", "v5"])
def test_other_heads_train(kind, tmp_path):
    if kind == "obb":
        d = make_landing_dataset(tmp_path / "landing", n_train=4, n_val=2, imgsz=64, seed=0)
        model = tiny_model("yolov8-obb.yaml")
    else:
        d = make_uad_dataset(tmp_path / "uad5", n_train=4, n_val=2, imgsz=64, seed=0)
        model = tiny_model("yolov5.yaml")
    run = train(base_cfg(d, tmp_path, model=model, epochs=1, batch=2))
    r = rows(run)[0]
    losses = [float(v) for k, v in r.items() if k.startswith("train/")]
    assert len(losses) == 3 and all(v == v and v >= 0 for v in losses)
    assert float(r["metrics/mAP50"]) >= 0.0
    assert load_model(run / "weights" / "last.pt").task == ("obb" if kind == "obb" else "detect")


@pytest.mark.gpu
def test_amp_training_on_cuda(data, tmp_path):
    run = train(base_cfg(data, tmp_path, epochs=1, device="0", amp=True))
    st = torch.load(run / "weights" / "last.pt", weights_only=True)["train_state"]
    assert st["scaler"] is not None and st["ema"]["updates"] > 0


def test_pretrained_weights_load_by_name_and_shape(data, tmp_path):
    from uadlib.engine import load_pretrained
    from uadlib.models import build_model

    run = train(base_cfg(data, tmp_path, epochs=1, val=False))
    src = read_checkpoint(run / "weights" / "last.pt")["model"]
    other = build_model(tiny_model(), nc=3)  # another class count: the class convolutions differ
    n = load_pretrained(other, run / "weights" / "last.pt", verbose=False)
    own = other.state_dict()
    assert 0 < n < len(own)
    assert n == sum(1 for k, v in src.items() if v.shape == own[k].shape)
    torch.testing.assert_close(own["model.0.conv.weight"], src["model.0.conv.weight"])
    wrapped = tmp_path / "wrapped.pt"
    torch.save({"ema": {f"module.{k}": v for k, v in src.items()}}, wrapped)
    assert load_pretrained(build_model(tiny_model(), nc=3), wrapped, verbose=False) == n
