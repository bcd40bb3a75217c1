"""Stereo input for ``uad-avoid``: a left/right image pair, two videos or two folders, as a stream of pairs.

Folders are paired by file name when both hold the same names (``left/000001.png`` with
``right/000001.png``), otherwise by sorted order, which then needs equal counts. Videos are read
frame by frame in step; the shorter one ends the stream.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from uadlib.core.images import read_image
from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.image import IMAGE_SUFFIXES
from uadlib.runtime.sources import is_video


@dataclass
class StereoPair:
    """One stereo frame; ``left``/``right`` are None when unreadable (``problem`` says why)."""

    name: str
    left: np.ndarray | None
    right: np.ndarray | None
    problem: str = ""
    fps: float | None = None


def _images(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)


def _folder_pairs(left: Path, right: Path) -> list[tuple[Path, Path]]:
    lefts, rights = _images(left), _images(right)
    if not lefts:
        raise RuntimeInputError(f"{left}: no images in this folder")
    if not rights:
        raise RuntimeInputError(f"{right}: no images in this folder")
    by_name = {p.name: p for p in rights}
    if all(p.name in by_name for p in lefts):
        return [(p, by_name[p.name]) for p in lefts]
    if len(lefts) != len(rights):
        raise RuntimeInputError(
            f"{left} holds {len(lefts)} images and {right} {len(rights)}, with different names: "
            "cannot pair them (use the same file names, or the same count in sorted order)"
        )
    return list(zip(lefts, rights))


def _read_pair(name: str, left: Path, right: Path) -> StereoPair:
    a, b = read_image(left), read_image(right)
    problems = [f"{p} cannot be read or decoded as an image" for p, img in ((left, a), (right, b)) if img is None]
    if not problems and a is not None and b is not None and a.shape[:2] != b.shape[:2]:
        problems.append(f"{left} is {a.shape[1]}x{a.shape[0]} but {right} is {b.shape[1]}x{b.shape[0]}")
    if problems:
        return StereoPair(name, None, None, "; ".join(problems))
    return StereoPair(name, a, b)


def _video_pairs(left: Path, right: Path) -> Iterator[StereoPair]:
    caps = [cv2.VideoCapture(str(p)) for p in (left, right)]
    try:
        for path, cap in zip((left, right), caps):
            if not cap.isOpened():
                raise RuntimeInputError(f"{path}: cannot be opened as a video")
        fps = caps[0].get(cv2.CAP_PROP_FPS) or 30.0
        index = 0
        while True:
            (ok_a, a), (ok_b, b) = caps[0].read(), caps[1].read()
            if not (ok_a and ok_b):
                break
            yield StereoPair(f"{left.stem}_{index:06d}", a, b, fps=fps)
            index += 1
        if index == 0:
            raise RuntimeInputError(f"{left}, {right}: no frame could be decoded")
    finally:
        for cap in caps:
            cap.release()


def stereo_pairs(left: str | Path, right: str | Path) -> Iterator[StereoPair]:
    """The stereo frames of two images, two videos or two folders (checked before the first frame)."""
    a, b = Path(left), Path(right)
    for p in (a, b):
        if not p.exists():
            raise RuntimeInputError(f"{p}: no such file or folder")
    if a.is_dir() != b.is_dir():
        raise RuntimeInputError(f"{a} and {b}: give two images, two videos or two folders, not a mix")
    if a.is_dir():
        pairs = _folder_pairs(a, b)
        return (_read_pair(pl.stem, pl, pr) for pl, pr in pairs)
    if is_video(a) != is_video(b):
        raise RuntimeInputError(f"{a} and {b}: give two images, two videos or two folders, not a mix")
    if is_video(a):
        return _video_pairs(a, b)
    return iter([_read_pair(a.stem, a, b)])


def count_pairs(left: str | Path, right: str | Path) -> int | None:
    """How many pairs :func:`stereo_pairs` will give (None for videos that do not say)."""
    a, b = Path(left), Path(right)
    if a.is_dir():
        return len(_folder_pairs(a, b))
    if is_video(a):
        counts = []
        for p in (a, b):
            cap = cv2.VideoCapture(str(p))
            counts.append(int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if cap.isOpened() else 0)
            cap.release()
        return min(counts) if min(counts) > 0 else None
    return 1
