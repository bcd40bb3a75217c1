"""The label cache: the result of a dataset scan, stored next to the labels.

Scanning decodes every image once (to verify it and learn its size) and parses every label file;
the cache saves that work on the next run. It is a plain ``.npz`` archive (numbers and strings
only, read with ``allow_pickle=False``: nothing in it can execute code) keyed by a hash of every
image and label path with its size and modification time, plus the task, the class count and the
cache version, so any change to the files or the parsing rules invalidates it. It is written to a
temporary file and renamed into place, so a killed run never leaves a half-written cache.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from pathlib import Path

import numpy as np

from uadlib.core.files import atomic_write

from .report import DatasetReport

CACHE_VERSION = 1


def cache_path(label_files) -> Path:
    """``labels/train/`` -> ``labels/train.cache.npz`` (the first label file's folder)."""
    folder = Path(label_files[0]).parent
    return folder.parent / f"{folder.name}.cache.npz"


def files_hash(im_files, label_files, task: str, nc: int | None) -> str:
    """SHA-256 over paths, sizes and mtimes of all files plus the settings that shape parsing."""
    h = hashlib.sha256(f"v{CACHE_VERSION}|{task}|{nc}".encode())
    for f in (*im_files, *label_files):
        try:
            st = os.stat(f)
            h.update(f"{f}|{st.st_size}|{st.st_mtime_ns}\n".encode())
        except OSError:
            h.update(f"{f}|missing\n".encode())
    return h.hexdigest()


def save_cache(path: Path, key: str, records: dict[str, np.ndarray], report: DatasetReport) -> bool:
    """Write the scan atomically; returns False (with a warning) when the folder is not writable.

    No fsync: a cache lost to a power cut is an unreadable file, which :func:`load_cache` rescans.
    """
    path = Path(path)
    try:
        with atomic_write(path, fsync=False) as fh:
            # allow_pickle is savez's default, spelled out so that no key of **records can be taken for it
            np.savez(
                fh,
                version=np.int64(CACHE_VERSION),
                hash=np.str_(key),
                report=np.str_(report.to_json()),
                allow_pickle=True,
                **records,
            )
    except OSError as err:
        if not os.access(path.parent, os.W_OK):
            warnings.warn(
                f"label cache not written: {path.parent} is not writable ({err.strerror or err})", stacklevel=3
            )
        else:
            warnings.warn(f"label cache not written to {path}: {err}", stacklevel=3)
        return False
    return True


def load_cache(path: Path, key: str) -> tuple[dict[str, np.ndarray], DatasetReport] | None:
    """The cached scan when the file exists, is readable and matches ``key``; else None."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as npz:
            if int(npz["version"]) != CACHE_VERSION or str(npz["hash"]) != key:
                return None
            data = {k: npz[k] for k in npz.files if k not in ("version", "hash", "report")}
            report = DatasetReport.from_json(str(npz["report"]))
    except (OSError, ValueError, KeyError, EOFError):  # unreadable or foreign file: rescan
        return None
    return data, report
