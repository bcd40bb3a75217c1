"""Where a checkpoint or an exported file comes from: library versions, git commit, dataset.

:func:`provenance` is the record the trainer stores in every checkpoint (key ``provenance``) and
``uad-export`` in the ONNX metadata: the uadlib and torch versions, the git commit of the working
directory when the run starts inside a git repository, and the dataset by its shipped name
(``synth-flight.yaml``) or by its path relative to the run folder. :func:`portable` rewrites the
absolute paths of a record so that no path of the training machine travels in a shipped file.

Standard library only (torch's version is read from the loaded module or the installed metadata),
so the deployment side may read these records too.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

from uadlib.core.resources import shipped_dir

GIT_TIMEOUT_S = 2.0
# strings that name a file of one machine: POSIX absolute paths, Windows drive or UNC paths (a ``~/...``
# path is the home folder of whoever reads it: portable, like the shipped data YAMLs' cache folders)
_ABSOLUTE = re.compile(r"^(/[^/\s]|[A-Za-z]:[\\/]|\\\\)")


def uadlib_version() -> str:
    """The installed distribution's version, else the package's ``__version__``, else ``"unknown"``."""
    try:
        return metadata.version("uadlib")
    except metadata.PackageNotFoundError:
        import uadlib

        return str(getattr(uadlib, "__version__", "unknown"))


def torch_version() -> str | None:
    """torch's version: the loaded module's, else the installed distribution's; None without torch."""
    loaded = sys.modules.get("torch")
    if loaded is not None and hasattr(loaded, "__version__"):
        return str(loaded.__version__)
    try:
        return metadata.version("torch")
    except metadata.PackageNotFoundError:
        return None


def git_record(cwd: str | os.PathLike | None = None, timeout: float = GIT_TIMEOUT_S) -> dict[str, Any] | None:
    """``{"commit": HEAD, "dirty": bool}`` of the git repository around ``cwd`` (default: the working
    directory); None outside a repository, without git, or when git does not answer within ``timeout``.

    ``dirty`` is True when tracked files differ from the commit (untracked files do not count).
    """
    where = str(cwd) if cwd is not None else None
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, timeout=timeout, check=False
        )
        if head.returncode != 0 or not re.fullmatch(r"[0-9a-f]{40,64}", head.stdout.strip()):
            return None
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):  # no git executable, or it hangs (network file system)
        return None
    record: dict[str, Any] = {"commit": head.stdout.strip()}
    if status.returncode == 0:
        record["dirty"] = bool(status.stdout.strip())
    return record


def is_absolute_path(text: str) -> bool:
    """Whether ``text`` names a file by an absolute path (POSIX, Windows drive or UNC; not ``~/...``)."""
    return bool(_ABSOLUTE.match(text))


def _shipped_name(path: Path) -> str | None:
    """The bare name of a shipped dataset YAML that ``path`` is (configs/data/NAME.yaml), else None."""
    try:
        folder = Path(str(shipped_dir("data"))).resolve()
        if path.resolve().parent == folder and (folder / path.name).is_file():
            return path.name
    except (OSError, ValueError):
        pass
    return None


def portable_path(path: str | os.PathLike, base: str | os.PathLike | None = None) -> str:
    """``path`` as it may travel: a shipped dataset YAML by its bare name; another absolute path relative
    to ``base`` (the run folder) when there is one on the same drive, else its bare file name; a relative
    path or a bare name unchanged."""
    text = os.fspath(path)
    if not is_absolute_path(text):
        return text
    p = Path(text)
    shipped = _shipped_name(p)
    if shipped is not None:
        return shipped
    if base is not None:
        try:
            return Path(os.path.relpath(p.resolve(), Path(base).expanduser().resolve())).as_posix()
        except ValueError:  # another drive (Windows): no relative path exists
            pass
    return PureWindowsPath(text).name if "\\" in text else PurePosixPath(text).name


def run_folder_of(model_file: str | os.PathLike) -> Path:
    """The folder a model file's relative records are relative to: the trainer's run folder for a file in
    ``RUN/weights/`` (where ``RUN/args.yaml`` exists), else the file's own folder."""
    path = Path(model_file).expanduser()
    in_run = path.parent.name == "weights" and (path.parent.parent / "args.yaml").is_file()
    return path.parent.parent if in_run else path.parent


def located(path: str | None, base: str | os.PathLike | None) -> str | None:
    """A recorded relative path as a file that exists: as given from the working directory, else from
    ``base`` (the run folder it was recorded against); None when neither holds it."""
    if not path:
        return None
    if Path(path).expanduser().is_file():
        return path
    if base is not None and not is_absolute_path(path):
        candidate = Path(base) / path
        if candidate.is_file():
            return os.fspath(candidate)
    return None


def portable(value: Any, base: str | os.PathLike | None = None) -> Any:
    """A copy of ``value`` (plain data: mappings, lists, tuples, strings ...) with every absolute path
    string rewritten by :func:`portable_path`; tensors and other values are returned as they are."""
    if isinstance(value, str):
        return portable_path(value, base) if is_absolute_path(value) else value
    if isinstance(value, Mapping):
        return {k: portable(v, base) for k, v in value.items()}
    if isinstance(value, list):
        return [portable(v, base) for v in value]
    if isinstance(value, tuple):
        return tuple(portable(v, base) for v in value)
    return value


def absolute_paths(value: Any, where: str = "") -> list[str]:
    """``"where: text"`` for every string in ``value`` (recursively) that is an absolute path."""
    found: list[str] = []
    if isinstance(value, str):
        if is_absolute_path(value):
            found.append(f"{where or '.'}: {value}")
    elif isinstance(value, Mapping):
        for k, v in value.items():
            found += absolute_paths(v, f"{where}.{k}")
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found += absolute_paths(v, f"{where}[{i}]")
    return found


def provenance(
    dataset: str | os.PathLike | None = None,
    run_dir: str | os.PathLike | None = None,
    cwd: str | os.PathLike | None = None,
) -> dict[str, Any]:
    """The provenance record: ``uadlib`` and ``torch`` versions, ``git`` (:func:`git_record` of ``cwd``;
    absent outside a repository) and ``dataset`` (:func:`portable_path` of the dataset YAML relative to
    ``run_dir``; absent when None)."""
    record: dict[str, Any] = {"uadlib": uadlib_version()}
    torch = torch_version()
    if torch is not None:
        record["torch"] = torch
    git = git_record(cwd)
    if git is not None:
        record["git"] = git
    if dataset is not None:
        record["dataset"] = portable_path(dataset, run_dir)
    return record
