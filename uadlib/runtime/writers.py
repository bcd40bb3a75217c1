"""Files ``uad-predict`` writes: YOLO-format label lines and the records of ``predictions.json``.

Label lines are normalised to the original image: ``cls cx cy w h [conf]`` for boxes,
``cls x1 y1 x2 y2 x3 y3 x4 y4 [conf]`` (the corners) for oriented boxes, the training formats.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from uadlib.core.files import atomic_write
from uadlib.runtime.results import ImageResult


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
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(line + "\n" for line in label_lines(result, save_conf)))
    return path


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
    with atomic_write(path, "w", encoding="utf-8") as fh:
        json.dump(records, fh, indent=1)
    return Path(path)
