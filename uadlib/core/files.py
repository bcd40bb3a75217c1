"""Atomic file writes (a reader never sees half a file, a killed writer never leaves one) and run folders."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

TEMP_SUFFIX = ".tmp"


def _plain_file_mode() -> int:
    """The permissions ``open`` would give a new file under the current umask (mkstemp's are 0o600)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def temp_name_pattern(path: str | os.PathLike) -> str:
    """The glob that matches the temporary files :func:`atomic_write` makes for ``path``."""
    return f".{Path(path).name}.*{TEMP_SUFFIX}"


def increment_path(path: str | os.PathLike, exist_ok: bool = False) -> Path:
    """Create and return ``path``, or ``path2``, ``path3`` ... when it already exists (``exp``, ``exp2``).

    Creation is atomic (``mkdir`` without ``exist_ok``), so two runs started at once never share a
    folder. With ``exist_ok`` the folder is reused.
    """
    path = Path(path)
    if exist_ok:
        path.mkdir(parents=True, exist_ok=True)
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    candidate, n = path, 2
    while True:
        try:
            candidate.mkdir()
            return candidate
        except FileExistsError:
            candidate = path.with_name(f"{path.name}{n}")
            n += 1


@contextmanager
def atomic_write(
    path: str | os.PathLike, mode: str = "wb", *, fsync: bool = True, encoding: str | None = None
) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on a clean exit rename it over ``path``.

    The temporary file is ``.NAME.XXXXXX.tmp`` in the same folder (a rename is atomic only within
    one file system); it is removed when the body raises, so the previous ``path`` stays intact.
    ``fsync`` flushes the data to disk before the rename, so a power cut cannot leave an empty file
    under the final name. Parent folders are created.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write: mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TEMP_SUFFIX, dir=path.parent)
    try:
        os.chmod(tmp, _plain_file_mode())
        with os.fdopen(fd, mode, encoding=encoding if "b" not in mode else None) as fh:
            yield fh
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """``obj`` as indented JSON (values JSON lacks, such as paths, as their text), written atomically:
    a reader beside a running job never sees half a file. No fsync: these are reports, not checkpoints."""
    with atomic_write(path, "w", encoding="utf-8", fsync=False) as f:
        f.write(json.dumps(obj, indent=2, default=str) + "\n")
    return Path(path)


class RunDirLocked(RuntimeError):
    """Another process owns the run folder (holds its lock file)."""


LOCK_NAME = ".lock"


class RunLock:
    """Exclusive ownership of a run folder for one run's lifetime: ``fcntl.flock`` on ``FOLDER/.lock``.

    The lock file holds the owner's pid. The operating system releases the lock when the process
    ends, however it ends (a kill -9 included), so a stale lock file never blocks a later run.
    ``RunLock(folder)`` takes the lock or raises :class:`RunDirLocked` naming the folder and the
    owner's pid; :meth:`release` (or leaving its ``with`` block) gives it up. Where ``fcntl`` does
    not exist (Windows) the lock is advisory only: taken, never refused.
    """

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.folder.mkdir(parents=True, exist_ok=True)
        self._fd: int | None = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            import fcntl
        except ImportError:  # pragma: no cover - no flock on this platform
            fcntl = None  # type: ignore[assignment]
        if fcntl is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                owner = os.pread(self._fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
                os.close(self._fd)
                self._fd = None
                raise RunDirLocked(
                    f"{self.folder} is in use by another run (pid {owner}); wait for it to end, "
                    "or choose another name (or exist_ok=false)"
                ) from None
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, f"{os.getpid()}\n".encode(), 0)

    @property
    def held(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        """Give the folder up (the lock file stays: removing it would race with a new owner)."""
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None

    def __enter__(self) -> RunLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __del__(self) -> None:
        self.release()


def remove_orphan_temps(folder: str | os.PathLike) -> list[Path]:
    """Remove the temporary files a killed :func:`atomic_write` left in ``folder`` (``.NAME.XXXX.tmp``).

    Only safe while no other process writes there: call it holding the folder's :class:`RunLock`.
    Returns the removed paths.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for p in folder.glob(f".*{TEMP_SUFFIX}"):
        if p.is_file() and p.name.count(".") >= 3:  # .NAME.XXXX.tmp (NAME may hold dots itself)
            p.unlink(missing_ok=True)
            removed.append(p)
    return removed


def set_aside(path: str | os.PathLike, tag: str = "prev") -> Path | None:
    """Rename an existing ``NAME.EXT`` to the first free ``NAME.TAG-N.EXT`` (N = 1, 2 ...); returns it, or None."""
    path = Path(path)
    if not path.exists():
        return None
    n = 1
    while True:
        target = path.with_name(f"{path.stem}.{tag}-{n}{path.suffix}")
        if not target.exists():
            os.replace(path, target)
            return target
        n += 1
