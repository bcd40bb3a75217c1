"""The output side every command shares: output folders checked before work, run names, the run-folder
owner, strict JSON and the one-line guard of a command's main."""

from __future__ import annotations

import errno
import json
import math

import numpy as np
import pytest

from uadlib.cli.args import guarded
from uadlib.core.files import (
    LOCK_NAME,
    OutputPathError,
    RunDirLocked,
    RunFolder,
    check_output_folder,
    check_run_name,
    dumps_json,
    write_json,
)


def test_an_output_folder_may_exist_or_be_creatable_and_nothing_stays_behind(tmp_path):
    assert check_output_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()  # checked, not created
    assert check_output_folder(tmp_path) == tmp_path
    assert list(tmp_path.iterdir()) == []  # the probe file is gone


def test_a_file_in_the_way_is_named_whether_it_is_the_folder_or_above_it(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputPathError, match=r"--project .*/f is a file, not a folder"):
        check_output_folder(tmp_path / "f", "--project")
    with pytest.raises(OutputPathError, match=r"lies under .*/f, which is a file"):
        check_output_folder(tmp_path / "f" / "runs")


def test_a_folder_that_takes_no_file_and_a_full_disk_are_refused(tmp_path, monkeypatch):
    import shutil
    import tempfile

    def refuse(*a, **k):
        raise PermissionError(errno.EROFS, "Read-only file system")

    with monkeypatch.context() as m:
        m.setattr(tempfile, "mkstemp", refuse)
        with pytest.raises(OutputPathError, match="cannot create files in .*Read-only file system"):
            check_output_folder(tmp_path / "out")
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage._replace(free=4096))
    with pytest.raises(OutputPathError, match=r"its disk is full \(4 KiB free\)"):
        check_output_folder(tmp_path)


@pytest.mark.parametrize("name", ["", ".", "..", "../x", "a/b", "../../x"])
def test_a_run_name_is_one_plain_component(name):
    with pytest.raises(OutputPathError, match="plain folder name"):
        check_run_name(name)


def test_plain_run_names_pass():
    assert check_run_name("exp") == "exp" and check_run_name("v4.seed-2") == "v4.seed-2"


def test_a_run_folder_increments_locks_and_releases(tmp_path):
    with RunFolder(tmp_path, "exp") as first:
        assert first.path == tmp_path / "exp" and first.created and first.lock.held
        assert (first.path / LOCK_NAME).is_file()
        with RunFolder(tmp_path, "exp") as second:  # a new run: exp2
            assert second.path == tmp_path / "exp2"
        with pytest.raises(RunDirLocked, match="in use by another run"):
            RunFolder(tmp_path, "exp", exist_ok=True)  # the same folder, owned: refused
        assert (tmp_path / "exp").is_dir()  # the refused run took nothing away
    assert not first.lock.held
    with RunFolder(tmp_path, "exp", exist_ok=True) as again:  # free again, reused
        assert again.path == tmp_path / "exp" and not again.created


def test_a_failed_run_removes_the_folder_it_created_and_keeps_a_reused_one(tmp_path):
    with pytest.raises(ValueError):
        with RunFolder(tmp_path, "exp") as run:
            (run.path / "partial.txt").write_text("x")
            raise ValueError("bad calibration")
    assert not (tmp_path / "exp").exists()
    (tmp_path / "kept").mkdir()
    (tmp_path / "kept" / "old.txt").write_text("user's work")
    with pytest.raises(ValueError):
        with RunFolder(tmp_path, "kept", exist_ok=True):
            raise ValueError("bad kind")
    assert (tmp_path / "kept" / "old.txt").read_text() == "user's work"


def test_a_run_that_began_its_work_keeps_its_folder_when_it_fails(tmp_path):
    with pytest.raises(ValueError):
        with RunFolder(tmp_path, "exp") as run:
            run.keep()  # e.g. training started: its checkpoints are worth keeping
            (run.path / "last.pt").write_text("epoch 1")
            raise ValueError("diverged")
    assert (tmp_path / "exp" / "last.pt").read_text() == "epoch 1" and not run.lock.held


def test_an_interrupted_run_keeps_its_folder_and_discard_removes_it(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with RunFolder(tmp_path, "exp") as run:
            (run.path / "records.csv").write_text("frame\n1\n")
            raise KeyboardInterrupt
    assert (tmp_path / "exp" / "records.csv").is_file()
    run = RunFolder(tmp_path, "empty")
    run.discard()
    assert not (tmp_path / "empty").exists() and not run.lock.held


def test_a_run_folder_checks_project_and_name_before_creating_anything(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputPathError, match="is a file"):
        RunFolder(tmp_path / "f", "exp")
    with pytest.raises(OutputPathError, match="plain folder name"):
        RunFolder(tmp_path, "../escape")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def _reject(constant):
    raise ValueError(f"non-standard JSON constant {constant}")


def test_json_is_strict_non_finite_numbers_become_null(tmp_path):
    obj = {"a": math.nan, "b": [1.5, -math.inf], "c": np.float32(2.5), "d": np.float64("nan"), "p": tmp_path}
    parsed = json.loads(dumps_json(obj), parse_constant=_reject)
    assert parsed == {"a": None, "b": [1.5, None], "c": 2.5, "d": None, "p": str(tmp_path)}
    path = write_json(tmp_path / "summary.json", {"mean_error": math.nan})
    assert json.loads(path.read_text(), parse_constant=_reject) == {"mean_error": None}


def test_the_guard_turns_interrupts_and_write_failures_into_one_line(capsys):
    def failing(exc):
        @guarded("uad-x", interrupted="continue with --resume runs/x")
        def main() -> int:
            raise exc

        return main()

    assert failing(KeyboardInterrupt()) == 130
    assert capsys.readouterr().err == "uad-x: interrupted; continue with --resume runs/x\n"
    assert failing(OutputPathError("--project runs is a file, not a folder")) == 2
    assert capsys.readouterr().err == "uad-x: error: --project runs is a file, not a folder\n"
    assert failing(RunDirLocked("runs/x is in use by another run (pid 7)")) == 2
    assert capsys.readouterr().err == "uad-x: error: runs/x is in use by another run (pid 7)\n"
    assert failing(OSError(errno.ENOSPC, "No space left on device", "runs/x/best.onnx")) == 2
    assert capsys.readouterr().err == "uad-x: error: runs/x/best.onnx: No space left on device\n"
    with pytest.raises(OSError):  # an OSError that names no file is a bug to show, not a user's mistake
        failing(OSError(errno.ENOSPC, "No space left on device"))
    with pytest.raises(ConnectionResetError):
        failing(ConnectionResetError(errno.ECONNRESET, "reset", "x"))


def test_the_guard_passes_the_exit_status_through():
    @guarded("uad-x")
    def main(status: int) -> int:
        return status

    assert main(0) == 0 and main(3) == 3


def test_ctrl_c_inside_a_writer_whose_cleanup_fails_stays_an_interrupt(tmp_path):
    """torch.save interrupted mid-write fails again in its zip writer's cleanup (a RuntimeError whose
    context is the KeyboardInterrupt): the write ends as the interrupt, and the previous file is intact."""
    from uadlib.core.files import atomic_write

    path = tmp_path / "last.pt"
    path.write_bytes(b"previous")

    def interrupted_writer(fh):
        try:
            fh.write(b"half")
            raise KeyboardInterrupt
        finally:
            raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 73088 vs 72984")

    with pytest.raises(KeyboardInterrupt):
        with atomic_write(path) as f:
            interrupted_writer(f)
    assert path.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["last.pt"]
    with pytest.raises(RuntimeError, match="unexpected pos"):  # without an interrupt, the error stays itself
        with atomic_write(path) as f:
            raise RuntimeError("unexpected pos")
