"""KITTI object labels and VisDrone-DET annotations -> YOLO (both: pixel boxes in text files).

KITTI (``training/image_2/*.png``, ``training/label_2/*.txt``): per line ``type truncated
occluded alpha x1 y1 x2 y2 h w l x y z rotation_y``; ``DontCare`` regions are skipped. Only the
training part has labels, so the validation split is carved from it (``val_fraction``).

VisDrone-DET (``<split>/images/*.jpg``, ``<split>/annotations/*.txt``): per line ``left, top,
width, height, score, category, truncation, occlusion``; category 0 (ignored regions) and 11
(others) are skipped, as the benchmark does.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..labels import IMAGE_SUFFIXES
from .common import Annotation, Object, image_size, write_yolo_dataset

KITTI_NAMES = ["Car", "Van", "Truck", "Pedestrian", "Person_sitting", "Cyclist", "Tram", "Misc"]
VISDRONE_NAMES = [
    "pedestrian",
    "people",
    "bicycle",
    "car",
    "van",
    "truck",
    "tricycle",
    "awning-tricycle",
    "bus",
    "motor",
]


def _image_for(stem: str, images_dir: Path) -> Path:
    for suffix in IMAGE_SUFFIXES:
        if (images_dir / (stem + suffix)).is_file():
            return images_dir / (stem + suffix)
    raise FileNotFoundError(f"no image {stem}.* in {images_dir}")


def read_kitti_txt(label_file: str | Path, image: str | Path) -> Annotation:
    label_file = Path(label_file)
    w, h = image_size(Path(image))
    ann = Annotation(Path(image), w, h)
    for lineno, line in enumerate(label_file.read_text().splitlines(), start=1):
        parts = line.split()
        if not parts or parts[0] == "DontCare":
            continue
        if len(parts) < 8:
            raise ValueError(f"{label_file}:{lineno}: expected at least 8 KITTI columns, got {len(parts)}")
        ann.objects.append(Object(parts[0], "box", tuple(float(v) for v in parts[4:8])))
    return ann


def convert_kitti(
    kitti_root: str | Path,
    out_dir: str | Path,
    names: list[str] | None = None,
    val_fraction: float = 0.2,
    seed: int = 0,
    class_map: Mapping[str, str | None] | None = None,
    image_mode: str = "copy",
) -> Path:
    """Convert KITTI ``training/`` to a YOLO dataset with a seeded random train / val split.

    ``names`` defaults to :data:`KITTI_NAMES`; returns the ``data.yaml`` path.
    """
    base = Path(kitti_root) / "training"
    label_dir, img_dir = base / "label_2", base / "image_2"
    if not label_dir.is_dir():
        raise FileNotFoundError(f"{label_dir} does not exist (expected KITTI layout training/label_2)")
    files = sorted(label_dir.glob("*.txt"))
    anns = [read_kitti_txt(f, _image_for(f.stem, img_dir)) for f in files]
    is_val = np.random.default_rng(seed).random(len(anns)) < val_fraction
    splits = {"train": [a for a, v in zip(anns, is_val) if not v], "val": [a for a, v in zip(anns, is_val) if v]}
    return write_yolo_dataset(out_dir, splits, "detect", names or list(KITTI_NAMES), class_map, image_mode)


def read_visdrone_txt(label_file: str | Path, image: str | Path) -> Annotation:
    label_file = Path(label_file)
    w, h = image_size(Path(image))
    ann = Annotation(Path(image), w, h)
    for lineno, line in enumerate(label_file.read_text().splitlines(), start=1):
        parts = [p for p in line.replace(",", " ").split() if p]
        if not parts:
            continue
        if len(parts) < 6:
            raise ValueError(f"{label_file}:{lineno}: expected 8 comma-separated VisDrone columns")
        left, top, bw, bh = (float(v) for v in parts[:4])
        cat = int(parts[5])
        if 1 <= cat <= 10:
            ann.objects.append(Object(VISDRONE_NAMES[cat - 1], "box", (left, top, left + bw, top + bh)))
    return ann


def convert_visdrone(
    splits: Mapping[str, str | Path],
    out_dir: str | Path,
    names: list[str] | None = None,
    class_map: Mapping[str, str | None] | None = None,
    image_mode: str = "copy",
) -> Path:
    """Convert VisDrone-DET folders ``{split: folder with images/ and annotations/}`` to YOLO."""
    parsed = {}
    for split, folder in splits.items():
        folder = Path(folder)
        ann_dir = folder / "annotations"
        if not ann_dir.is_dir():
            raise FileNotFoundError(f"{ann_dir} does not exist (expected VisDrone layout)")
        files = sorted(ann_dir.glob("*.txt"))
        parsed[split] = [read_visdrone_txt(f, _image_for(f.stem, folder / "images")) for f in files]
    if names is None:
        mapping = dict(class_map or {})
        names = list(dict.fromkeys(n for n in (mapping.get(c, c) for c in VISDRONE_NAMES) if n is not None))
    return write_yolo_dataset(out_dir, parsed, "detect", names, class_map, image_mode)
