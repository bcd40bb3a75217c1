"""uad-train's reliability promises: one owner per run folder, nothing mixed or lost on a rerun, sizes
rounded to the stride, true messages from the non-finite guard, corrupt checkpoints named, user
errors in one line with exit status 2 and no folder left behind.

The CLI runs in-process (``main([...])`` returns the exit status); tiny model, 64 px, 1 epoch.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml

from uadlib.cli.train import main
from uadlib.core.files import RunLock
from uadlib.engine import loop as loop_module
from uadlib.engine.data_setup import thread_count
from uadlib.engine.guard import NonFiniteGuard, StepSnapshot

from .conftest import tiny_model_config, train_args, truncate


@pytest.fixture(scope="module")
def tiny_v5_yaml(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("models5") / "tiny-v5.yaml"
    path.write_text(yaml.safe_dump(tiny_model_config("yolov5.yaml")))
    return path


def args(tmp_path, model, data, *extra: str) -> list[str]:
    return train_args(tmp_path / "runs", model, data, *extra)


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def one_line_error(err: str) -> None:
    assert "Traceback" not in err
    assert len([ln for ln in err.splitlines() if "error" in ln.lower()]) == 1, err


# ---------------------------------------------------------------- one owner per run folder
def test_a_run_folder_in_use_is_refused_and_left_as_it_was(tmp_path, tiny_yaml, uad_1cls, capsys):
    run = tmp_path / "runs" / "busy"
    run.mkdir(parents=True)
    (run / "args.yaml").write_text("owner: the other run\n")
    with RunLock(run):  # another run owns it
        rc = main(args(tmp_path, tiny_yaml, uad_1cls, "name=busy", "exist_ok=true"))
    err = capsys.readouterr().err
    assert rc == 2 and str(run) in err and f"pid {os.getpid()}" in err
    one_line_error(err)
    assert (run / "args.yaml").read_text() == "owner: the other run\n"  # nothing of the refused run written
    assert not (run / "weights").exists() and not (run / "results.csv").exists()


def test_the_lock_is_released_after_a_run_and_after_an_exception(tmp_path, tiny_yaml, uad_1cls, monkeypatch):
    assert main(args(tmp_path, tiny_yaml, uad_1cls, "name=r")) == 0
    RunLock(tmp_path / "runs" / "r").release()  # free again

    def boom(self, epoch):
        raise KeyboardInterrupt

    monkeypatch.setattr(loop_module.EpochLoop, "run", boom)
    assert main(args(tmp_path, tiny_yaml, uad_1cls, "name=r", "exist_ok=true")) == 130  # Ctrl-C: one line
    RunLock(tmp_path / "runs" / "r").release()


def test_a_rerun_into_the_same_folder_starts_a_fresh_log_with_its_own_columns(
    tmp_path, tiny_yaml, tiny_v5_yaml, uad_1cls
):
    assert main(args(tmp_path, tiny_yaml, uad_1cls, "name=same", "exist_ok=true")) == 0
    run = tmp_path / "runs" / "same"
    first = rows(run / "results.csv")
    # a model with another loss layout (v5: box, obj, cls) into the same folder
    assert main(args(tmp_path, tiny_v5_yaml, uad_1cls, "name=same", "exist_ok=true")) == 0
    now = rows(run / "results.csv")
    assert len(now) == 1 and "train/obj_loss" in now[0]  # not appended under the old header
    assert rows(run / "results.prev-1.csv") == first  # the old log kept aside, whole
    assert yaml.safe_load((run / "args.yaml").read_text())["model"] == str(tiny_v5_yaml)


def test_orphaned_temporary_files_are_removed_when_a_run_starts(tmp_path, tiny_yaml, uad_1cls):
    run = tmp_path / "runs" / "orphans"
    (run / "weights").mkdir(parents=True)
    orphans = [
        run / "weights" / ".last.pt.k2j3h4.tmp",
        run / "weights" / ".best.pt.abcdef.tmp",
        run / ".args.yaml.zz9911.tmp",
    ]
    for p in orphans:
        p.write_bytes(b"half a checkpoint")
    keep = run / "weights" / "notes.tmp"  # not an atomic_write name: left alone
    keep.write_text("mine")
    assert main(args(tmp_path, tiny_yaml, uad_1cls, "name=orphans", "exist_ok=true")) == 0
    assert not any(p.exists() for p in orphans) and keep.exists()


# ---------------------------------------------------------------- imgsz and the stride
@pytest.mark.parametrize(("imgsz", "rounded"), [(100, 128), (70, 96)])
def test_imgsz_not_a_multiple_of_the_stride_is_rounded_up_with_a_warning(tmp_path, tiny_yaml, uad_1cls, imgsz, rounded):
    a = args(tmp_path, tiny_yaml, uad_1cls, f"name=s{imgsz}", "val=false")
    a[a.index("imgsz=64")] = f"imgsz={imgsz}"
    with pytest.warns(
        UserWarning, match=f"imgsz {imgsz} is not a multiple of the model's largest stride 32; using {rounded}"
    ):
        assert main(a) == 0
    run = tmp_path / "runs" / f"s{imgsz}"
    assert yaml.safe_load((run / "args.yaml").read_text())["imgsz"] == rounded
    assert (run / "weights" / "last.pt").is_file()


# ---------------------------------------------------------------- the non-finite guard tells the truth
def test_an_abort_before_any_checkpoint_says_none_was_written(tmp_path, tiny_yaml, uad_1cls, capsys):
    rc = main(args(tmp_path, tiny_yaml, uad_1cls, "name=nan", "lr0=1e30", "nan_abort=1", "warmup_epochs=0"))
    err = capsys.readouterr().err
    weights = tmp_path / "runs" / "nan" / "weights"
    assert rc == 1 and "Traceback" not in err
    assert "No checkpoint was written yet" in err and "holds the last finite weights" not in err
    assert not any(weights.iterdir())


def test_a_step_with_a_non_finite_result_is_undone_and_the_run_keeps_finite_weights(tmp_path, tiny_yaml, uad_1cls):
    with pytest.warns(RuntimeWarning, match="optimizer step skipped"):
        rc = main(args(tmp_path, tiny_yaml, uad_1cls, "name=huge", "lr0=1e30", "warmup_epochs=0"))
    assert rc == 0
    ckpt = torch.load(tmp_path / "runs" / "huge" / "weights" / "last.pt", weights_only=True)
    for state in (ckpt["model"], ckpt["train_state"]["model"]):
        assert all(torch.isfinite(v).all() for v in state.values() if v.is_floating_point())
    assert ckpt["train_state"]["guard"]["skipped"] >= 1


@pytest.mark.parametrize("optimizer", ["SGD", "AdamW"])
def test_the_step_snapshot_restores_weights_buffers_and_optimizer_state(optimizer):
    torch.manual_seed(0)
    model = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.BatchNorm1d(4))
    params = list(model.parameters())
    opt = torch.optim.SGD(params, lr=0.1, momentum=0.9) if optimizer == "SGD" else torch.optim.AdamW(params, lr=0.1)
    for _ in range(2):  # some optimizer state
        model(torch.randn(5, 3)).sum().backward()
        opt.step()
        opt.zero_grad()
    tensors = list(model.state_dict().values())
    snap = StepSnapshot()
    snap.take(tensors, params, opt, ema_updates=7)
    before = [t.clone() for t in tensors]
    opt_before = {k: v.clone() for st in opt.state.values() for k, v in st.items() if isinstance(v, torch.Tensor)}
    model(torch.randn(5, 3)).sum().backward()  # the forward changes the BatchNorm statistics, the step the rest
    opt.step()
    assert snap.restore(tensors, params, opt) == {"ema_updates": 7}
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), before))
    opt_after = {k: v for st in opt.state.values() for k, v in st.items() if isinstance(v, torch.Tensor)}
    assert all(torch.equal(opt_after[k], v) for k, v in opt_before.items())


def test_a_diverging_loss_is_warned_about_once():
    guard = NonFiniteGuard()
    assert not guard.observe(0, [71.0, 70.0, 75.0, 80.0])
    with pytest.warns(RuntimeWarning, match="diverging"):
        assert guard.observe(1, [1e4, 1e6, 1.8e8, 2e8, 3e8])
    assert not guard.observe(2, [1e9, 1e9, 1e9])  # once per run
    restored = NonFiniteGuard()
    restored.load_state_dict(guard.state_dict())  # the reference survives a resume
    assert restored.reference == guard.reference == 75.0 and restored.diverged_warned
    assert not NonFiniteGuard().observe(0, [math.nan, math.inf])


# ---------------------------------------------------------------- corrupt checkpoints
@pytest.fixture
def finished_run(tmp_path, tiny_yaml, uad_1cls):
    assert main(args(tmp_path, tiny_yaml, uad_1cls, "name=done", "epochs=2", "save_period=1")) == 0
    return tmp_path / "runs" / "done"


def test_resuming_from_a_corrupt_last_pt_names_it_and_the_intact_alternative(finished_run, capsys):
    weights = finished_run / "weights"
    truncate(weights / "last.pt")
    assert main(["--resume", str(finished_run)]) == 2
    err = capsys.readouterr().err
    one_line_error(err)
    assert str(weights / "last.pt") in err and "is intact (epoch 2)" in err and "--resume" in err  # the newest one
    for name in ("epoch1.pt", "epoch2.pt", "best.pt"):
        (weights / name).unlink()
    assert main(["--resume", str(finished_run)]) == 2
    err = capsys.readouterr().err
    one_line_error(err)
    assert "no other readable checkpoint" in err


def test_resuming_a_finished_run_says_so_and_changes_nothing(finished_run, capsys):
    log = (finished_run / "results.csv").read_text()
    stamp = (finished_run / "weights" / "last.pt").stat().st_mtime_ns
    assert main(["--resume", str(finished_run)]) == 0
    out = capsys.readouterr().out
    assert "is complete (2/2 epochs)" in out and "validating" not in out
    assert (finished_run / "results.csv").read_text() == log
    assert (finished_run / "weights" / "last.pt").stat().st_mtime_ns == stamp


# ---------------------------------------------------------------- user errors: one line, exit 2, nothing left
def _bad_weights(tmp_path: Path, kind: str) -> Path:
    path = tmp_path / f"bad-{kind}.pt"
    if kind == "text":
        path.write_text("not a checkpoint\n")
    elif kind == "truncated":
        torch.save({"model": {"w": torch.zeros(100)}}, path)
        truncate(path)
    elif kind == "pickle":  # a pickled object: loading it would run code; weights_only refuses it
        torch.save({"model": torch.nn.Linear(2, 2)}, path)
    return path


USER_ERRORS = [
    # (id, overrides (callable of tmp_path and fixtures), what the message must name)
    ("device", lambda t, d: ["device=cuda:7"], "cuda:7"),
    ("device-name", lambda t, d: ["device=gpu0"], "gpu0"),
    ("loss-key", lambda t, d: ["obj=1.0"], "obj"),
    ("mosaic", lambda t, d: ["mosaic=2"], "mosaic"),
    ("unknown-key", lambda t, d: ["epoch=3"], "epoch"),
    ("batch", lambda t, d: ["batch=0"], "batch"),
    ("all-images-unusable", lambda t, d: [f"data={d['unusable']}"], "none of the 3 images is usable"),
    ("missing-data", lambda t, d: [f"data={t / 'nope.yaml'}"], "nope.yaml"),
    ("weights-missing", lambda t, d: [f"weights={t / 'missing.pt'}"], "missing.pt"),
    ("weights-text", lambda t, d: [f"weights={_bad_weights(t, 'text')}"], "bad-text.pt"),
    ("weights-truncated", lambda t, d: [f"weights={_bad_weights(t, 'truncated')}"], "bad-truncated.pt"),
    ("weights-pickle", lambda t, d: [f"weights={_bad_weights(t, 'pickle')}"], "bad-pickle.pt"),
]


@pytest.mark.parametrize(("case", "extra", "named"), USER_ERRORS, ids=[c[0] for c in USER_ERRORS])
def test_a_user_error_is_one_line_exit_2_and_leaves_no_run_folder(
    tmp_path, tiny_yaml, uad_1cls, unusable_data, capsys, case, extra, named
):
    rc = main(args(tmp_path, tiny_yaml, uad_1cls, "name=failed", *extra(tmp_path, {"unusable": unusable_data})))
    err = capsys.readouterr().err
    assert rc == 2 and named in err, err
    one_line_error(err)
    assert not (tmp_path / "runs" / "failed").exists()
    assert "weights_only=False" not in err  # never the advice to load a file's code


# ---------------------------------------------------------------- threads
def test_thread_count_follows_the_usable_cores_the_load_and_the_key():
    assert thread_count(3) == (3, "threads key")
    assert thread_count(None, cores=2, load=1.0, current=2)[0] == 1  # another job keeps one core busy
    assert thread_count(None, cores=8, load=0.0, current=8)[0] == 8
    assert thread_count(None, world_size=4, cores=8, load=0.0, current=8)[0] == 2
    assert thread_count(None, cores=8, load=0.0, current=1)[0] == 1  # OMP_NUM_THREADS=1 stays 1
    assert thread_count(None, cores=2, load=9.0, current=2)[0] == 1  # never 0


def test_one_thread_either_way_measures_no_load(monkeypatch):
    from uadlib.engine import data_setup

    def fail(*_a, **_k):
        raise AssertionError("measured the load although the answer is 1 thread anyway")

    monkeypatch.setattr(data_setup, "busy_elsewhere", fail)
    assert thread_count(None, cores=8, current=1)[0] == 1  # OMP_NUM_THREADS=1
    assert thread_count(None, world_size=2, cores=2, current=2)[0] == 1  # one core per rank


STAT = """cpu  400 0 100 1000 0 0 0 0 0 0
cpu0 100 0 25 250 0 0 0 0 0 0
cpu1 {u1} 0 25 {i1} 0 0 0 0 0 0
cpu2 {u2} 0 25 {i2} 0 0 0 0 0 0
intr 12345
"""


def test_busy_elsewhere_counts_the_usable_cores_less_this_process(tmp_path, monkeypatch):
    from uadlib.engine import data_setup

    before, after = tmp_path / "a", tmp_path / "b"
    before.write_text(STAT.format(u1=100, i1=250, u2=100, i2=250))
    # over the interval cpu1 is fully busy (100 ticks of 100), cpu2 half (50 of 100); cpu0 is not ours
    after.write_text(STAT.format(u1=200, i1=250, u2=150, i2=300))
    assert data_setup._cpu_times({1, 2}, str(before)) == [(125, 375), (125, 375)]
    files = iter([str(before), str(after)])
    monkeypatch.setattr(data_setup, "_affinity", lambda: {1, 2})
    monkeypatch.setattr(
        data_setup, "_cpu_times", lambda cpus, stat=None, read=data_setup._cpu_times: read(cpus, next(files))
    )
    clock = iter([0.0, 0.5])  # this process used half a core over the interval
    monkeypatch.setattr(data_setup.time, "process_time", lambda: next(clock))
    ticks = iter([10.0, 11.0])
    monkeypatch.setattr(data_setup.time, "monotonic", lambda: next(ticks))
    monkeypatch.setattr(data_setup.time, "sleep", lambda s: None)
    assert data_setup.busy_elsewhere() == pytest.approx(1.5 - 0.5)


def test_the_run_summary_names_the_threads_and_restores_them(tmp_path, tiny_yaml, uad_1cls, capsys):
    before = torch.get_num_threads()
    assert main(args(tmp_path, tiny_yaml, uad_1cls, "name=t", "threads=1", "verbose=true")) == 0
    assert "1 threads (threads key)" in capsys.readouterr().out
    assert torch.get_num_threads() == before


def test_loader_workers_run_single_threaded():
    import cv2

    from uadlib.data.loader import _seed_worker

    n, c = torch.get_num_threads(), cv2.getNumThreads()
    try:
        torch.set_num_threads(2)
        _seed_worker(0)
        assert torch.get_num_threads() == 1 and cv2.getNumThreads() == 1  # 0 (sequential) reads back as 1
    finally:
        torch.set_num_threads(n)
        cv2.setNumThreads(c)


def test_close_mosaic_beyond_the_run_is_warned_about(tmp_path, tiny_yaml, uad_1cls):
    a = args(tmp_path, tiny_yaml, uad_1cls, "name=cm", "val=false")
    a[a.index("close_mosaic=0")] = "close_mosaic=10"
    with pytest.warns(UserWarning, match="close_mosaic.*10 >= epochs 1"):
        assert main(a) == 0


# ---------------------------------------------------------------- slow: real processes
_TRAIN = "import sys; from uadlib.cli.train import main; sys.exit(main(sys.argv[1:]))"


@pytest.mark.slow
def test_two_concurrent_runs_of_one_name_never_share_the_folder(tmp_path, tiny_yaml, uad_1cls):
    a = args(tmp_path, tiny_yaml, uad_1cls, "name=both", "exist_ok=true", "epochs=3", "threads=1")
    first = subprocess.Popen(
        [sys.executable, "-c", _TRAIN, *a], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    lock = tmp_path / "runs" / "both" / ".lock"
    deadline = time.time() + 120
    while not (lock.is_file() and lock.read_text().strip() == str(first.pid)) and time.time() < deadline:
        time.sleep(0.1)
    second = subprocess.run([sys.executable, "-c", _TRAIN, *a], capture_output=True, text=True, timeout=300)
    first.communicate(timeout=600)
    assert first.returncode == 0
    if second.returncode == 2:  # the usual case: refused while the first one ran
        assert f"pid {first.pid}" in second.stderr and "Traceback" not in second.stderr
        assert [int(r["epoch"]) for r in rows(tmp_path / "runs" / "both" / "results.csv")] == [1, 2, 3]
    else:  # the first one had already finished: the second ran alone after it, its log fresh
        assert second.returncode == 0
        assert [int(r["epoch"]) for r in rows(tmp_path / "runs" / "both" / "results.csv")] == [1, 2, 3]


@pytest.mark.slow
def test_a_run_killed_mid_training_loses_nothing_and_resumes(tmp_path, tiny_yaml, uad_1cls):
    a = args(tmp_path, tiny_yaml, uad_1cls, "name=killed", "epochs=30", "threads=1", "val=false")
    proc = subprocess.Popen([sys.executable, "-c", _TRAIN, *a], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    last = tmp_path / "runs" / "killed" / "weights" / "last.pt"
    deadline = time.time() + 300
    while not last.is_file() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.kill()  # SIGKILL: no cleanup of any kind
    proc.wait()
    weights = last.parent
    (weights / ".last.pt.k1ll3d.tmp").write_bytes(b"what a killed write leaves")
    epoch = torch.load(last, weights_only=True)["epoch"]  # whole, never truncated
    assert main(["--resume", str(last.parent.parent), "progress=false"]) == 0
    assert not list(weights.glob(".*.tmp"))
    assert torch.load(last, weights_only=True)["epoch"] == 29 > epoch


_FORKED_WORKERS = """
import sys, torch
from uadlib.data import YOLODataset, build_dataloader
torch.set_num_threads(2)  # the parent's thread pools are in use when the workers fork
a = torch.randn(500, 500)
for _ in range(3):
    a @ a
ds = YOLODataset(sys.argv[1], imgsz=64, augment=True, verbose=False)
for _ in build_dataloader(ds, 2, workers=2):
    pass
print("ok")
"""


def test_single_threaded_workers_do_not_deadlock_after_a_multithreaded_parent(uad_1cls):
    images = uad_1cls.parent / "images" / "train"
    proc = subprocess.run(
        [sys.executable, "-c", _FORKED_WORKERS, str(images)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]


# ---------------------------------------------------------------- kill -9 in the middle of a checkpoint write
_SLOW_SAVE = """
import sys, time, torch
from uadlib.models.checkpoint import atomic_save

real_save = torch.save

def slow_save(obj, f):  # writes half of the bytes, signals, then hangs: the parent kills it here
    import io
    buf = io.BytesIO()
    real_save(obj, buf)
    data = buf.getvalue()
    f.write(data[: len(data) // 2])
    f.flush()
    print("writing", flush=True)
    time.sleep(60)
    f.write(data[len(data) // 2 :])

torch.save = slow_save
atomic_save({"model": {"w": torch.full((50000,), 2.0)}, "model_yaml": {}, "epoch": 2}, sys.argv[1])
"""


def test_a_kill_during_a_checkpoint_write_leaves_the_previous_checkpoint_whole(tmp_path):
    last = tmp_path / "weights" / "last.pt"
    last.parent.mkdir()
    torch.save({"model": {"w": torch.full((50000,), 1.0)}, "model_yaml": {}, "epoch": 1}, last)
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_SAVE, str(last)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "writing"
        proc.kill()  # SIGKILL: no handler, no cleanup runs
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -9
    orphans = list(last.parent.glob(".last.pt.*.tmp"))
    assert len(orphans) == 1 and orphans[0].stat().st_size > 0  # the half-written file, never renamed
    kept = torch.load(last, weights_only=True)
    assert kept["epoch"] == 1 and torch.equal(kept["model"]["w"], torch.full((50000,), 1.0))
