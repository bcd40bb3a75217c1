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
