"""Files ``uad-predict`` writes: YOLO-format label lines, drawn images and the records of ``predictions.json``.

Label lines are normalised to the original image: ``cls cx cy w h [conf]`` for boxes,
``cls x1 y1 x2 y2 x3 y3 x4 y4 [conf]`` (the corners) for oriented boxes, the training formats.
Every file is written atomically (:func:`uadlib.core.files.atomic_write`): a failed write keeps the
previous file, and the error names the file (:func:`named_errors`).
"""

from __future__ import annotations

import errno
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from uadlib.core.files import atomic_write, dumps_json
from uadlib.runtime.results import ImageResult

# the reasons a write fails because of where it writes (what uadlib.cli.args.guarded reports in one line)
_PLACE_ERRNOS = frozenset(
    getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EROFS", "EACCES", "EPERM") if hasattr(errno, n)
)


@contextmanager
def named_errors(path: str | os.PathLike, temp_prefix: str | None = None) -> Iterator[None]:
    """A failed write in the body (a full disk, a read-only folder) re-raised naming ``path``: Python's
    errors of a write into an open file carry no file name, and a message without one says nothing.
    ``temp_prefix``: errors naming a file whose name starts with it (the temporary files that become
    ``path``) are about ``path`` too."""
    try:
        yield
    except OSError as e:
        if e.errno not in _PLACE_ERRNOS:
            raise
        about_a_temp = temp_prefix is not None and Path(str(e.filename)).name.startswith(temp_prefix)
        if e.filename is not None and not about_a_temp:
            raise
        raise OSError(e.errno, e.strerror, str(path)) from None


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """``data`` into ``path`` atomically (parents created)."""
    with named_errors(path), atomic_write(path, "wb", fsync=False) as fh:
        fh.write(data)
    return Path(path)


def label_lines(result: ImageResult, save_conf: bool = False) -> list[str]:
    h, w = result.orig_shape
    lines = []
    if result.task == "obb":
        rows = (result.polygons / [w, h]).reshape(-1, 8).tolist()
    else:
        b = result.xyxy.astype(np.float64)
        rows = np.stack(
            (
                (b[:, 0] + b[:, 2]) / 2 / w,
                (b[:, 1] + b[:, 3]) / 2 / h,
                (b[:, 2] - b[:, 0]) / w,
                (b[:, 3] - b[:, 1]) / h,
            ),
            1,
        ).tolist()
    for k, vals, conf in zip(result.cls.tolist(), rows, result.conf.tolist()):
        text = " ".join(f"{v:.6f}" for v in vals)
        lines.append(f"{k} {text} {conf:.5f}" if save_conf else f"{k} {text}")
    return lines


def write_labels(path: str | os.PathLike, result: ImageResult, save_conf: bool = False) -> Path:
    """The label file of one image (empty when nothing was detected: an image of background)."""
    return write_bytes(path, "".join(line + "\n" for line in label_lines(result, save_conf)).encode())


def prediction_record(source: Path, frame: int | None, result: ImageResult) -> dict:
    """One entry of predictions.json: the source, frame number, image size and the detections."""
    return {
        "source": str(source),
        "frame": frame,
        "height": result.orig_shape[0],
        "width": result.orig_shape[1],
        "task": result.task,
        "detections": result.to_dicts(),
    }


def write_json(path: str | os.PathLike, records: list[dict]) -> Path:
    """``predictions.json``: strict JSON (a non-finite number as null), written atomically."""
    return write_bytes(path, dumps_json(records, indent=1).encode("utf-8"))
