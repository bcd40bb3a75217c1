"""Atomic file writes (a reader never sees half a file, a killed writer never leaves one) and run folders."""

from __future__ import annotations

import json
import math
import os
import shutil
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
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        # a failed write (disk full) names no file, and torch.save turns it into a RuntimeError whose
        # context is the OSError: name the file, so that the command can say which write failed
        cause = e if isinstance(e, OSError) else e.__context__
        if isinstance(cause, OSError) and cause.errno and cause.filename is None:
            raise OSError(cause.errno, cause.strerror, str(path)) from e
        # Ctrl-C inside torch.save: its zip writer's cleanup then fails too ("unexpected pos") and hides
        # the interrupt; the write was the user's stop, so it ends as one (the previous file is intact)
        if not isinstance(e, KeyboardInterrupt) and _interrupted(e):
            raise KeyboardInterrupt from None
        raise


def _interrupted(error: BaseException) -> bool:
    """Whether a KeyboardInterrupt is among the exceptions ``error`` was raised while handling."""
    seen: set[int] = set()
    cause: BaseException | None = error
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__context__
    return False


def _finite(obj: Any) -> Any:
    """``obj`` with every NaN or infinite float as None: strict JSON has no NaN, and parsers other than
    Python's reject the bare ``NaN`` that ``json.dumps`` writes by default."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if hasattr(obj, "item") and getattr(obj, "ndim", None) == 0:  # a numpy or torch scalar
        return _finite(obj.item())
    return obj


def dumps_json(obj: Any, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj``: non-finite numbers as ``null``, values JSON lacks (paths ...) as text."""
    return json.dumps(_finite(obj), indent=indent, default=str, allow_nan=False)


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """``obj`` as indented strict JSON (:func:`dumps_json`), written atomically: a reader beside a running
    job never sees half a file. No fsync: these are reports, not checkpoints."""
    with atomic_write(path, "w", encoding="utf-8", fsync=False) as f:
        f.write(dumps_json(obj) + "\n")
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


# -- the output side: every command checks where it will write before any work starts ------------------------

MIN_FREE_BYTES = 1 << 20  # below 1 MiB nothing a command writes fits (a label file, a small ONNX file does not)


class OutputPathError(OSError):
    """An output location a command cannot write to (a file in the way, no permission, a full disk): the
    message names the path and the reason on one line."""


def check_output_folder(path: str | os.PathLike, what: str = "output folder", min_free: int = MIN_FREE_BYTES) -> Path:
    """Raise :class:`OutputPathError` unless ``path`` is a folder (or can become one) that takes new files.

    Checked before any work starts, so that a long run cannot fail at its first write: the nearest
    existing ancestor must be a folder, a probe file must be creatable in it (what an immutable or
    read-only-mounted folder refuses even to root, for whom permission bits say nothing), and its
    file system must have ``min_free`` bytes left. Creates nothing that stays.
    """
    path = Path(path)
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        where = "is a file" if existing == path else f"lies under {existing}, which is a file"
        raise OutputPathError(f"{what} {path} {where}, not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".uadlib-probe.", suffix=TEMP_SUFFIX, dir=existing)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise OutputPathError(f"{what} {path}: cannot create files in {existing} ({e.strerror})") from None
    free = shutil.disk_usage(existing).free
    if free < min_free:
        raise OutputPathError(f"{what} {path}: its disk is full ({free // 1024} KiB free)")
    return path


def check_run_name(name: str) -> str:
    """A run folder's name is one path component: ``--name ../../x`` would write outside ``--project``."""
    if not name or name in (".", "..") or "/" in name or os.sep in name or (os.altsep and os.altsep in name):
        raise OutputPathError(f"run name {name!r} must be a plain folder name (no '/', not '.' or '..')")
    return name


class RunFolder:
    """One run's folder, owned for the run's lifetime: checked, created (``exp``, ``exp2`` ...) and locked.

    ``RunFolder(project, name, exist_ok)`` checks ``project`` (:func:`check_output_folder`) and ``name``
    (:func:`check_run_name`), creates the folder (reused with ``exist_ok``) and takes its
    :class:`RunLock`, so two runs never write one folder (:class:`RunDirLocked` names the owner). As a
    context manager it releases the lock on exit; when the body fails (anything but an interrupt, whose
    records stay), a folder this run created is removed again, so a failed run leaves nothing behind;
    :meth:`keep` marks the point from which what the run writes stays.
    """

    def __init__(self, project: str | os.PathLike, name: str, exist_ok: bool = False, what: str = "--project"):
        check_run_name(name)
        target = Path(project) / name
        check_output_folder(target if exist_ok and target.is_dir() else project, what)
        self.created = not (exist_ok and target.is_dir())
        self.path = increment_path(target, exist_ok=exist_ok)
        try:
            self.lock = RunLock(self.path)
        except RunDirLocked:
            if self.created:
                shutil.rmtree(self.path, ignore_errors=True)
            raise

    def keep(self) -> None:
        """From here on the folder stays whatever happens: the run has begun writing work worth keeping."""
        self.created = False

    def discard(self) -> None:
        """Remove the folder if this run created it (a run that produced nothing); release the lock."""
        self.lock.release()
        if self.created:
            shutil.rmtree(self.path, ignore_errors=True)

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        if exc_type is not None and not issubclass(exc_type, KeyboardInterrupt):
            self.discard()
        self.lock.release()
