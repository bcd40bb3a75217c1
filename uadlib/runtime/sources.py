"""What ``uad-predict`` reads: an image, a folder, a glob pattern or a video, as a stream of frames."""

from __future__ import annotations

import glob
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from uadlib.core.images import read_image
from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.image import IMAGE_SUFFIXES

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".wmv", ".mpg", ".mpeg", ".webm", ".flv", ".ts", ".gif")


def is_video(path: str | Path) -> bool:
    return Path(path).suffix.lower() in VIDEO_SUFFIXES


def _known(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in IMAGE_SUFFIXES + VIDEO_SUFFIXES


@dataclass
class Frame:
    """One image to predict on: ``image`` is None when it could not be read (``problem`` says why)."""

    path: Path
    image: np.ndarray | None
    index: int | None = None  # frame number within a video, None for an image file
    fps: float | None = None
    problem: str = ""


def resolve_source(source: str | Path) -> list[Path]:
    """The image and video files ``source`` names: a file, a folder (not recursive) or a glob pattern.

    Raises :class:`RuntimeInputError` for a missing path and for a folder or pattern without any.
    """
    text = str(source)
    path = Path(text)
    if path.is_file():
        return [path]
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if _known(p))
        if not files:
            raise RuntimeInputError(f"{source}: no images or videos in this folder")
        return files
    if glob.has_magic(text):
        files = sorted(Path(p) for p in glob.glob(text, recursive=True) if _known(Path(p)))
        if not files:
            raise RuntimeInputError(f"{source}: no images or videos match this pattern")
        return files
    raise RuntimeInputError(f"{source}: no such file or folder")


def count_frames(files: Sequence[Path]) -> int:
    """Images count one each, videos their frame count (as the container reports it)."""
    total = 0
    for f in files:
        if is_video(f):
            cap = cv2.VideoCapture(str(f))
            total += max(int(cap.get(cv2.CAP_PROP_FRAME_COUNT)), 0) if cap.isOpened() else 1
            cap.release()
        else:
            total += 1
    return total


def _video_frames(path: Path) -> Iterator[Frame]:
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        yield Frame(path, None, problem="cannot be opened as a video")
        return
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    try:
        index = 0
        while True:
            ok, img = cap.read()
            if not ok:
                break
            yield Frame(path, img, index, fps)
            index += 1
        if index == 0:
            yield Frame(path, None, problem="no frame could be decoded")
    finally:
        cap.release()


def iter_frames(files: Sequence[Path]) -> Iterator[Frame]:
    """Frames of the files in order: one per image (None where undecodable), every frame of a video."""
    for f in files:
        if is_video(f):
            yield from _video_frames(f)
        else:
            img = read_image(f)
            yield Frame(f, img, problem="" if img is not None else "cannot be read or decoded as an image")
