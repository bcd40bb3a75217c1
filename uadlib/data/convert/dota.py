"""DOTA oriented labels -> YOLO-OBB.

DOTA layout: ``<root>/<split>/images/*.png`` and ``<root>/<split>/labelTxt/*.txt``, one object
per line ``x1 y1 x2 y2 x3 y3 x4 y4 class difficult`` in pixels, optionally after the header lines
``imagesource:...`` and ``gsd:...``. Corners are kept as given (the loader fits the rotated
rectangle); images are measured to normalise.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from ..labels import IMAGE_SUFFIXES
from .common import Annotation, Object, image_size, write_yolo_dataset

DOTA_V1_NAMES = [
    "plane",
    "ship",
    "storage-tank",
    "baseball-diamond",
    "tennis-court",
    "basketball-court",
    "ground-track-field",
    "harbor",
    "bridge",
    "large-vehicle",
    "small-vehicle",
    "helicopter",
    "roundabout",
    "soccer-ball-field",
    "swimming-pool",
]


def read_dota_txt(label_file: str | Path, image: str | Path, skip_difficult: bool = False) -> Annotation:
    """Parse one DOTA label file; malformed lines raise with the file and line number."""
    label_file = Path(label_file)
    w, h = image_size(Path(image))
    ann = Annotation(Path(image), w, h)
    for lineno, line in enumerate(label_file.read_text(encoding="utf-8").splitlines(), start=1):
        parts = line.split()
        if not parts or line.startswith(("imagesource", "gsd")):
            continue
        if len(parts) < 9:
            raise ValueError(f"{label_file}:{lineno}: expected 'x1 y1 ... x4 y4 class [difficult]', got {line!r}")
        try:
            pts = tuple(float(v) for v in parts[:8])
        except ValueError as err:
            raise ValueError(f"{label_file}:{lineno}: non-numeric corner ({err})") from err
        if skip_difficult and len(parts) > 9 and parts[9] == "1":
            continue
        ann.objects.append(Object(parts[8], "poly", pts))
    return ann


def _image_for(label_file: Path, images_dir: Path) -> Path:
    for suffix in IMAGE_SUFFIXES:
        cand = images_dir / (label_file.stem + suffix)
        if cand.is_file():
            return cand
    raise FileNotFoundError(f"{label_file}: no image {label_file.stem}.* in {images_dir}")


def convert_dota(
    dota_root: str | Path,
    out_dir: str | Path,
    names: list[str] | None = None,
    splits: Sequence[str] = ("train", "val"),
    skip_difficult: bool = False,
    class_map: Mapping[str, str | None] | None = None,
    image_mode: str = "copy",
) -> Path:
    """Convert a DOTA-layout folder to a YOLO-OBB dataset; returns the ``data.yaml`` path.

    ``names`` defaults to every class found (sorted); pass :data:`DOTA_V1_NAMES` for the
    official DOTA-v1.0 order. Splits missing from ``dota_root`` are skipped.
    """
    dota_root = Path(dota_root)
    parsed = {}
    for split in splits:
        label_dir, img_dir = dota_root / split / "labelTxt", dota_root / split / "images"
        if not label_dir.is_dir():
            continue
        files = sorted(label_dir.glob("*.txt"))
        parsed[split] = [read_dota_txt(f, _image_for(f, img_dir), skip_difficult) for f in files]
    if not parsed:
        raise FileNotFoundError(f"{dota_root}: none of the splits {list(splits)} has a labelTxt/ folder")
    return write_yolo_dataset(out_dir, parsed, "obb", names, class_map, image_mode)
