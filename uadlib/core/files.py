"""Atomic file writes (a reader never sees half a file, a killed writer never leaves one) and run folders."""

from __future__ import annotations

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
def atomic_write(path: str | os.PathLike, mode: str = "wb", *, fsync: bool = True,
                 encoding: str | None = None) -> Iterator[IO[Any]]:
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
