"""Fault injection for the output side: a file where a folder should be, an immutable folder, a full disk.

The tests run as root, for whom permission bits stop nothing, so a folder is made unwritable with
``chattr +i`` (refused even to root) and a disk is filled for real on a small tmpfs. Where the machine
cannot do either (no ``chattr`` on this file system, no permission to mount), the test is skipped with
the reason. Every fault is undone however the test ends.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest


def file_in_way(tmp_path: Path, name: str = "f") -> Path:
    """A plain file at ``tmp_path/name``: given as an output folder, it is in the way."""
    path = tmp_path / name
    path.write_text("x")
    return path


def _run(*cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(cmd), capture_output=True, text=True, timeout=60)


@contextmanager
def immutable_dir(path: Path) -> Iterator[Path]:
    """``path`` (created) with the immutable attribute: no file can be created, renamed or removed in it,
    not even by root. Skips the test where ``chattr`` is missing or the file system lacks the attribute."""
    path.mkdir(parents=True, exist_ok=True)
    if shutil.which("chattr") is None:
        pytest.skip("chattr is not installed: cannot make a folder read-only for root")
    done = _run("chattr", "+i", str(path))
    if done.returncode != 0:
        pytest.skip(f"chattr +i {path} failed ({done.stderr.strip() or done.returncode}): no immutable folders here")
    try:
        yield path
    finally:
        _run("chattr", "-i", str(path))


@contextmanager
def tmpfs(path: Path, size_kib: int = 256) -> Iterator[Path]:
    """A tmpfs of ``size_kib`` KiB mounted on ``path`` (created). Skips the test where mounting is not
    permitted (no root, a container without the capability)."""
    path.mkdir(parents=True, exist_ok=True)
    if shutil.which("mount") is None:
        pytest.skip("mount is not installed: cannot make a small disk")
    done = _run("mount", "-t", "tmpfs", "-o", f"size={size_kib}k", "tmpfs", str(path))
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs on {path} ({done.stderr.strip() or done.returncode})")
    try:
        yield path
    finally:
        if _run("umount", str(path)).returncode != 0:
            _run("umount", "-l", str(path))  # something still open there: detach it now, freed when closed


def fill(folder: Path, leave_kib: int = 0) -> Path:
    """Fill ``folder``'s file system with one file until ``leave_kib`` KiB are left (0: until it is full)."""
    filler = folder / ".filler"
    chunk = b"\0" * 65536
    with filler.open("wb") as f:
        while shutil.disk_usage(folder).free > leave_kib * 1024 + len(chunk):
            try:
                f.write(chunk)
                f.flush()
            except OSError:
                break
    return filler


@contextmanager
def full_disk(path: Path, size_kib: int = 256, leave_kib: int = 0) -> Iterator[Path]:
    """``path`` on a tmpfs of ``size_kib`` KiB filled up to ``leave_kib`` KiB free (skips as :func:`tmpfs`)."""
    with tmpfs(path, size_kib) as mounted:
        fill(mounted, leave_kib)
        yield mounted


def temp_files(folder: Path) -> list[Path]:
    """What an atomic writer left in ``folder`` (``.NAME.XXXX.tmp`` files and folders), recursively."""
    return sorted(p for p in folder.rglob(".*.tmp"))
