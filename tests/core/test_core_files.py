"""atomic_write: the file appears whole or not at all, with the permissions of a plain open."""

from __future__ import annotations

import os
import stat

import pytest

from uadlib.core.files import atomic_write, temp_name_pattern


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def _temps(path):
    return sorted(path.parent.glob(temp_name_pattern(path)))


def test_a_clean_exit_renames_the_temporary_file_into_place(tmp_path):
    path = tmp_path / "out.bin"
    with atomic_write(path) as f:
        f.write(b"abc")
        assert not path.exists()  # nothing under the final name until the body is done
        assert len(_temps(path)) == 1
    assert path.read_bytes() == b"abc"
    assert _temps(path) == []
    with atomic_write(path) as f:  # replaces an existing file
        f.write(b"new")
    assert path.read_bytes() == b"new" and _temps(path) == []


def test_an_exception_in_the_body_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "last.pt"
    path.write_bytes(b"old contents")
    with pytest.raises(RuntimeError, match="killed"):
        with atomic_write(path) as f:
            f.write(b"half of the new")
            raise RuntimeError("killed mid-write")
    assert path.read_bytes() == b"old contents"
    assert _temps(path) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["last.pt"]
    with pytest.raises(KeyboardInterrupt):  # BaseException too (Ctrl-C)
        with atomic_write(tmp_path / "fresh.pt") as f:
            raise KeyboardInterrupt
    assert not (tmp_path / "fresh.pt").exists() and _temps(tmp_path / "fresh.pt") == []


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_permissions_are_those_of_a_plain_open(tmp_path, umask):
    old = os.umask(umask)
    try:
        plain = tmp_path / f"plain{umask:o}"
        with open(plain, "wb") as f:
            f.write(b"x")
        atomic = tmp_path / f"atomic{umask:o}"
        with atomic_write(atomic) as f:
            f.write(b"x")
    finally:
        os.umask(old)
    assert _mode(atomic) == _mode(plain) == 0o666 & ~umask


def test_text_mode_and_encoding(tmp_path):
    path = tmp_path / "notes.txt"
    with atomic_write(path, "w", encoding="utf-8") as f:
        f.write("höhe 12 m\n")
    assert path.read_text(encoding="utf-8") == "höhe 12 m\n"
    with atomic_write(path, "w", encoding="latin-1", fsync=False) as f:
        f.write("ü")
    assert path.read_bytes() == "ü".encode("latin-1")


def test_parent_folders_are_created_and_other_modes_refused(tmp_path):
    path = tmp_path / "a" / "b" / "c.txt"
    with atomic_write(path, "w") as f:
        f.write("ok")
    assert path.read_text() == "ok"
    for mode in ("a", "r+", "ab", "x"):
        with pytest.raises(ValueError, match="mode must be"):
            with atomic_write(tmp_path / "bad", mode):
                pass
    assert not (tmp_path / "bad").exists()


# ---------------------------------------------------------------- run folders: one owner, orphans, set aside
def test_a_run_lock_refuses_a_second_owner_naming_the_folder_and_the_pid(tmp_path):
    from uadlib.core.files import RunDirLocked, RunLock

    with RunLock(tmp_path / "run") as lock:
        assert lock.held and (tmp_path / "run" / ".lock").read_text().strip() == str(os.getpid())
        with pytest.raises(RunDirLocked, match=rf"{tmp_path / 'run'} is in use by another run \(pid {os.getpid()}\)"):
            RunLock(tmp_path / "run")
    assert not lock.held
    RunLock(tmp_path / "run").release()  # free once released


def test_a_run_lock_is_released_by_an_exception_and_by_the_owners_death(tmp_path):
    import subprocess
    import sys

    from uadlib.core.files import RunDirLocked, RunLock

    with pytest.raises(KeyError), RunLock(tmp_path / "run"):
        raise KeyError("boom")
    RunLock(tmp_path / "run").release()
    code = (
        "import sys, time; from uadlib.core.files import RunLock; lock = RunLock(sys.argv[1]); "
        "print('locked', flush=True); time.sleep(60)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "run")], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
        with pytest.raises(RunDirLocked, match=f"pid {proc.pid}"):
            RunLock(tmp_path / "run")
    finally:
        proc.kill()  # SIGKILL: the process cannot clean up, the kernel drops its lock
        proc.wait()
    RunLock(tmp_path / "run").release()  # a stale lock file never blocks


def test_orphaned_temporary_files_are_removed_and_nothing_else(tmp_path):
    from uadlib.core.files import remove_orphan_temps

    target = tmp_path / "last.pt"
    with pytest.raises(RuntimeError), atomic_write(target) as f:
        f.write(b"x")
        orphan = _temps(target)[0]
        os.link(orphan, tmp_path / ".last.pt.killed1.tmp")  # what a killed writer leaves
        raise RuntimeError
    others = [tmp_path / "notes.tmp", tmp_path / ".hidden", tmp_path / "last.pt.tmp"]
    for p in others:
        p.write_text("keep")
    assert remove_orphan_temps(tmp_path) == [tmp_path / ".last.pt.killed1.tmp"]
    assert all(p.exists() for p in others)
    assert remove_orphan_temps(tmp_path / "missing") == []


def test_set_aside_keeps_every_previous_file(tmp_path):
    from uadlib.core.files import set_aside

    log = tmp_path / "results.csv"
    assert set_aside(log) is None
    for text in ("first", "second"):
        log.write_text(text)
        set_aside(log)
    assert not log.exists()
    assert (tmp_path / "results.prev-1.csv").read_text() == "first"
    assert (tmp_path / "results.prev-2.csv").read_text() == "second"
