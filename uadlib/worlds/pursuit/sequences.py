"""Synthetic pursuit sequences: frames of :class:`uadlib.worlds.pursuit.world.PursuitWorld` with per-frame
ground truth, written and read in the usual single-object-tracking layout::

    <out>/<name>/img/00001.jpg, 00002.jpg, ...
    <out>/<name>/groundtruth_rect.txt   one "x,y,w,h" line per frame (pixels; "NaN,NaN,NaN,NaN" when absent)
    <out>/<name>/distance.txt           one distance per frame (metres, camera centre to target centre)

Boxes are stored as ``x, y`` = the top-left corner and ``w, h`` in pixel-edge coordinates, the
xyxy box ``(x, y, x + w, y + h)`` of :meth:`PursuitWorld.target_box`.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from uadlib.core.images import read_image
from uadlib.worlds.pursuit.world import PursuitWorld

JPEG_QUALITY = 92
FOLLOWERS = ("scripted",)


@dataclass
class PursuitSequence:
    """``frames`` (T, H, W, 3) uint8 BGR, ``boxes`` (T, 4) float32 xyxy (NaN rows where the target is not
    visible), ``distances`` (T,) float32 metres, and the sequence's ``name``."""

    frames: np.ndarray
    boxes: np.ndarray
    distances: np.ndarray
    name: str

    def __len__(self) -> int:
        return len(self.frames)


def sequence_seed(seed: int, index: int) -> int:
    """The world seed of sequence ``index`` of a set written with ``seed``."""
    return int(np.random.default_rng([int(seed), int(index), 1501]).integers(2**31))


def make_pursuit_sequence(
    seed: int, n_frames: int = 150, image_size: tuple[int, int] = (640, 480), follower: str = "scripted"
) -> PursuitSequence:
    """Render ``n_frames`` consecutive frames of world ``seed`` seen by the scripted follower (its own
    smooth motion, not tracking). The first frames do not depend on ``n_frames``."""
    if follower not in FOLLOWERS:
        raise ValueError(f"make_pursuit_sequence: follower must be one of {FOLLOWERS}, got {follower!r}")
    if n_frames < 1:
        raise ValueError(f"make_pursuit_sequence: n_frames must be at least 1, got {n_frames}")
    world = PursuitWorld(seed, image_size, follower=follower)
    width, height = world.rig.width, world.rig.height
    frames = np.empty((n_frames, height, width, 3), np.uint8)
    boxes = np.full((n_frames, 4), np.nan, np.float32)
    distances = np.empty(n_frames, np.float32)
    for k in range(n_frames):
        frames[k] = world.render()
        box = world.target_box()
        if box is not None:
            boxes[k] = box
        distances[k] = world.target_distance()
        world.step()
    return PursuitSequence(frames, boxes, distances, f"pursuit_{int(seed)}")


def write_sequence(sequence: PursuitSequence, folder: str | Path) -> Path:
    """Write one sequence into ``folder`` (created; replaced if it holds a sequence already)."""
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        (tmp / "img").mkdir()
        for k, frame in enumerate(sequence.frames):
            ok, buf = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if not ok:
                raise RuntimeError(f"JPEG encoding failed for frame {k} of {sequence.name}")
            (tmp / "img" / f"{k + 1:05d}.jpg").write_bytes(buf.tobytes())
        xywh = np.concatenate([sequence.boxes[:, :2], sequence.boxes[:, 2:] - sequence.boxes[:, :2]], 1)
        lines = [",".join("NaN" if np.isnan(v) else f"{v:.3f}" for v in row) for row in xywh]
        (tmp / "groundtruth_rect.txt").write_text("\n".join(lines) + "\n")
        (tmp / "distance.txt").write_text("\n".join(f"{d:.4f}" for d in sequence.distances) + "\n")
        if folder.exists():
            if not (folder / "groundtruth_rect.txt").is_file():
                raise FileExistsError(f"{folder} exists and is not a pursuit sequence; not overwriting it")
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return folder


def write_sequences(
    out_dir: str | Path,
    n_sequences: int = 8,
    seed: int = 0,
    n_frames: int = 150,
    image_size: tuple[int, int] = (640, 480),
) -> Path:
    """Render and write ``n_sequences`` sequences ``pursuit_000``, ``pursuit_001``, ... under ``out_dir``;
    sequence ``i`` is world :func:`sequence_seed` ``(seed, i)``. Returns ``out_dir``."""
    if n_sequences < 1:
        raise ValueError(f"write_sequences: n_sequences must be at least 1, got {n_sequences}")
    out = Path(out_dir).expanduser()
    for i in range(n_sequences):
        seq = make_pursuit_sequence(sequence_seed(seed, i), n_frames, image_size)
        seq.name = f"pursuit_{i:03d}"
        write_sequence(seq, out / seq.name)
    return out


def _read_rows(path: Path, width: int) -> np.ndarray:
    rows = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        fields = line.replace("\t", ",").replace(" ", ",").split(",")
        values = [v for v in fields if v]
        try:
            row = [float(v) for v in values]
        except ValueError:
            raise ValueError(f"{path}:{n}: expected {width} numbers, got {line!r}") from None
        if len(row) != width:
            raise ValueError(f"{path}:{n}: expected {width} numbers, got {len(row)}")
        rows.append(row)
    return np.array(rows, np.float64).reshape(-1, width)


def read_sequence(folder: str | Path) -> PursuitSequence:
    """Read a sequence folder of the layout above (``distance.txt`` is optional: NaN distances without it)."""
    folder = Path(folder)
    gt_file = folder / "groundtruth_rect.txt"
    if not gt_file.is_file():
        raise FileNotFoundError(f"{folder}: no groundtruth_rect.txt")
    images = sorted((folder / "img").glob("*.jpg"))
    xywh = _read_rows(gt_file, 4)
    if len(images) != len(xywh):
        raise ValueError(f"{folder}: {len(images)} images in img/ but {len(xywh)} rows in groundtruth_rect.txt")
    dist_file = folder / "distance.txt"
    distances = _read_rows(dist_file, 1)[:, 0] if dist_file.is_file() else np.full(len(xywh), np.nan)
    if len(distances) != len(xywh):
        raise ValueError(f"{folder}: {len(distances)} rows in distance.txt but {len(xywh)} frames")
    frames = []
    for path in images:
        img = read_image(path)
        if img is None:
            raise ValueError(f"{path}: not a readable image")
        frames.append(img)
    boxes = np.concatenate([xywh[:, :2], xywh[:, :2] + xywh[:, 2:]], 1).astype(np.float32)
    stack = np.stack(frames) if frames else np.zeros((0, 0, 0, 3), np.uint8)
    return PursuitSequence(stack, boxes, distances.astype(np.float32), folder.name)


def sequence_folders(root: str | Path) -> list[Path]:
    """The sequence folders under ``root`` (those with a ``groundtruth_rect.txt``), sorted by name."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: not a folder")
    return sorted(p for p in root.iterdir() if p.is_dir() and (p / "groundtruth_rect.txt").is_file())


def load_sequences(root: str | Path) -> list[PursuitSequence]:
    """Read every sequence under ``root`` (the layout :func:`write_sequences` writes)."""
    return [read_sequence(p) for p in sequence_folders(root)]
