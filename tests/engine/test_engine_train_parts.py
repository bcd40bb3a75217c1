"""Trainer parts against hand-computed values: parameter groups, schedules, warm-up, EMA, guard, sampling."""

import math
import random

import numpy as np
import pytest
import torch
from torch import nn

from uadlib.core.files import increment_path
from uadlib.engine.ema import ModelEMA
from uadlib.engine.guard import NonFiniteGuard, NonFiniteLossError
from uadlib.engine.optim import (
    accumulation_steps,
    apply_warmup,
    build_optimizer,
    lr_factor,
    param_groups,
    warmup_iterations,
)
from uadlib.engine.results import ResultsCSV
from uadlib.engine.sampling import EpochSampler, SeededDataset
from uadlib.engine.state import all_finite, rng_state, set_rng_state
from uadlib.models import atomic_save


def _net():
    return nn.Sequential(nn.Conv2d(3, 4, 3, bias=False), nn.BatchNorm2d(4), nn.Conv2d(4, 2, 1), nn.Linear(2, 2))


def test_param_groups_exclude_norms_and_biases_from_decay():
    net = _net()
    net[2].weight.requires_grad_(False)  # frozen tensors (like the DFL conv) are not optimised
    decay, norm, bias = param_groups(net)
    ids = lambda ps: {id(p) for p in ps}  # noqa: E731
    assert ids(decay) == {id(net[0].weight), id(net[3].weight)}
    assert ids(norm) == {id(net[1].weight)}
    assert ids(bias) == {id(net[1].bias), id(net[2].bias), id(net[3].bias)}
    opt = build_optimizer(net, "SGD", lr=0.01, momentum=0.9, weight_decay=1e-3)
    assert [g["weight_decay"] for g in opt.param_groups] == [1e-3, 0.0, 0.0]
    assert all(g["nesterov"] and g["momentum"] == 0.9 for g in opt.param_groups)
    adamw = build_optimizer(net, "AdamW", lr=1e-3, momentum=0.8, weight_decay=0.05)
    assert isinstance(adamw, torch.optim.AdamW) and adamw.param_groups[0]["betas"] == (0.8, 0.999)
    assert [g["weight_decay"] for g in adamw.param_groups] == [0.05, 0.0, 0.0]


def test_every_trainable_parameter_of_a_detector_is_in_exactly_one_group():
    from uadlib.models import build_model

    model = build_model("uad-yolov8-v4.yaml")
    groups = param_groups(model)
    flat = [id(p) for g in groups for p in g]
    assert len(flat) == len(set(flat))
    assert set(flat) == {id(p) for p in model.parameters() if p.requires_grad}


def test_lr_schedules_hand_values():
    lin = lr_factor(10, 0.1)
    assert lin(0) == pytest.approx(1.0) and lin(10) == pytest.approx(0.1) and lin(5) == pytest.approx(0.55)
    cos = lr_factor(10, 0.1, cosine=True)
    assert cos(0) == pytest.approx(1.0) and cos(10) == pytest.approx(0.1) and cos(5) == pytest.approx(0.55)
    assert cos(2.5) == pytest.approx(0.1 + 0.9 * (1 + math.cos(math.pi / 4)) / 2)
    # extra epochs after the schedule stay at its final rate (the linear rule would go below it, the
    # cosine one climb back)
    assert [lin(x) for x in (11, 15, 30)] == pytest.approx([0.1] * 3)
    assert [cos(x) for x in (11, 15, 30)] == pytest.approx([0.1] * 3)


def test_warmup_ramps_lr_and_momentum_linearly():
    assert warmup_iterations(3, 10) == 100  # at least 100 iterations
    assert warmup_iterations(3, 1000) == 3000 and warmup_iterations(0, 1000) == 0
    opt = build_optimizer(_net(), "SGD", lr=0.01, momentum=0.937)
    apply_warmup(opt, 25, 100, factor=0.5, warmup_bias_lr=0.1, warmup_momentum=0.8, momentum=0.937)
    lrs = [g["lr"] for g in opt.param_groups]
    assert lrs[0] == pytest.approx(0.25 * 0.005) and lrs[1] == pytest.approx(0.25 * 0.005)
    assert lrs[2] == pytest.approx(0.1 + 0.25 * (0.005 - 0.1))  # biases fall from warmup_bias_lr
    assert opt.param_groups[0]["momentum"] == pytest.approx(0.8 + 0.25 * 0.137)
    assert accumulation_steps(0, 100, 64, 8) == 1 and accumulation_steps(50, 100, 64, 8) == round(4.5)
    assert accumulation_steps(500, 100, 64, 8) == 8 and accumulation_steps(5, 0, 64, 128) == 1


def test_ema_follows_the_ramped_decay():
    net = _net()
    ema = ModelEMA(net, decay=0.9, tau=2.0)
    start = {k: v.clone() for k, v in ema.module.state_dict().items()}
    with torch.no_grad():
        for p in net.parameters():
            p.add_(1.0)
        net[1].running_mean.fill_(2.0)
        net[1].num_batches_tracked.fill_(7)
    ema.update(net)
    ema.update(net)
    # two updates towards a constant target m: e2 = m + d1 d2 (e0 - m)
    d1, d2 = 0.9 * (1 - math.exp(-1 / 2)), 0.9 * (1 - math.exp(-2 / 2))
    target = net.state_dict()
    got = ema.module.state_dict()
    for k in ("0.weight", "1.bias", "1.running_mean", "3.weight"):
        want = target[k] + d1 * d2 * (start[k] - target[k])
        torch.testing.assert_close(got[k], want)
    assert int(got["1.num_batches_tracked"]) == 7 and ema.updates == 2
    assert not any(p.requires_grad for p in ema.module.parameters()) and not ema.module.training


def test_guard_counts_and_aborts_after_consecutive_bad_steps():
    guard = NonFiniteGuard(abort_after=3, enabled_warnings=False)
    guard.bad(0, 0)
    guard.bad(0, 1)
    guard.good()
    guard.bad(0, 3)
    guard.bad(0, 4)
    assert guard.skipped == 4 and guard.consecutive == 2
    with pytest.raises(NonFiniteLossError, match=r"3 consecutive optimizer steps.*epoch 1, batch 6"):
        guard.bad(0, 5)
    with pytest.warns(RuntimeWarning, match="optimizer step skipped"):
        NonFiniteGuard(abort_after=5).bad(2, 0)


def test_increment_path(tmp_path):
    assert increment_path(tmp_path / "exp") == tmp_path / "exp"
    assert increment_path(tmp_path / "exp") == tmp_path / "exp2"
    assert increment_path(tmp_path / "exp") == tmp_path / "exp3"
    assert increment_path(tmp_path / "exp", exist_ok=True) == tmp_path / "exp"


def test_results_csv_appends_and_truncates_on_resume(tmp_path):
    log = ResultsCSV(tmp_path / "results.csv")
    for e in (1, 2, 3):
        log.append({"epoch": e, "train/box_loss": 1.0 / e, "lr/pg0": 0.01})
    assert [r["epoch"] for r in log.read()] == [1.0, 2.0, 3.0]
    again = ResultsCSV(tmp_path / "results.csv", keep_until=2)  # last.pt holds epoch 2: row 3 is dropped
    assert [r["epoch"] for r in again.read()] == [1.0, 2.0]
    assert again.read()[1]["train/box_loss"] == pytest.approx(0.5)


class _Draws(torch.utils.data.Dataset):
    """Returns the index and a draw of its rng: the augmentation stand-in."""

    rng = np.random.default_rng(0)

    def __len__(self):
        return 10

    def __getitem__(self, i):
        return i, float(self.rng.random())


def test_epoch_sampler_and_seeded_samples_depend_only_on_seed_epoch_index():
    ds = SeededDataset(_Draws(), seed=3)
    s1, s2 = EpochSampler(ds, seed=3), EpochSampler(ds, seed=3)
    s1.set_epoch(4)
    s2.set_epoch(4)
    order = list(s1)
    assert order == list(s2) and all(e == 4 for _, e in order)
    assert sorted(i for i, _ in order) == list(range(10))
    s2.set_epoch(5)
    assert [i for i, _ in s2] != [i for i, _ in order]
    forward = {k: ds[k] for k in order}
    backward = {k: ds[k] for k in reversed(order)}  # another order (another worker) draws the same
    assert forward == backward
    assert ds[(2, 4)] != ds[(2, 5)]
    shards = [list(EpochSampler(ds, num_replicas=2, rank=r, seed=3)) for r in (0, 1)]
    assert not {i for i, _ in shards[0]} & {i for i, _ in shards[1]}


def test_seeded_dataset_through_worker_processes_matches_the_main_process():
    ds = SeededDataset(_Draws(), seed=1)
    sampler = EpochSampler(ds, seed=1)
    sampler.set_epoch(2)
    loaders = [torch.utils.data.DataLoader(ds, batch_size=3, sampler=sampler, num_workers=w) for w in (0, 2)]
    batches = [[(b[0].tolist(), b[1].tolist()) for b in loader] for loader in loaders]
    assert batches[0] == batches[1]


def test_rng_state_round_trip_through_a_weights_only_checkpoint(tmp_path):
    random.seed(1)
    np.random.seed(2)
    torch.manual_seed(3)
    state = rng_state()
    want = (random.random(), np.random.rand(), torch.rand(1).item())
    atomic_save({"rng": state}, tmp_path / "s.pt")
    loaded = torch.load(tmp_path / "s.pt", weights_only=True)["rng"]
    random.seed(9)
    np.random.seed(9)
    torch.manual_seed(9)
    set_rng_state(loaded)
    assert (random.random(), np.random.rand(), torch.rand(1).item()) == want


def test_all_finite():
    assert all_finite({"a": torch.ones(2), "n": torch.tensor(3)})
    assert not all_finite({"a": torch.tensor([1.0, float("nan")])})
    assert not all_finite({"a": torch.tensor([float("inf")])})


def test_results_csv_rows_are_added_by_an_atomic_rewrite(tmp_path, monkeypatch):
    """A failed write (a full disk) leaves the previous log whole, never half a row."""
    import csv as csv_module
    import errno

    from uadlib.engine.results import ResultsCSV

    log = ResultsCSV(tmp_path / "results.csv")
    log.append({"epoch": 1, "loss": 0.5})
    log.append({"epoch": 2, "loss": 0.25})
    before = (tmp_path / "results.csv").read_bytes()

    def full_disk(self, rows):  # half a row goes out, then the disk is full
        self.writer.writerow(["3", "0.1"])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(csv_module.DictWriter, "writerows", full_disk)
    with pytest.raises(OSError):
        log.append({"epoch": 3, "loss": 0.125})
    assert (tmp_path / "results.csv").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]  # no temporary file left
