"""COCO JSON (object detection) -> YOLO.

COCO boxes are ``[x, y, w, h]`` with ``(x, y)`` the top-left corner in continuous pixel
coordinates; crowd annotations (``iscrowd: 1``) mark regions, not objects, and are skipped.
Classes are the file's categories in increasing id order (COCO ids have gaps; YOLO ids do not).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from .common import Annotation, Object, write_yolo_dataset


def read_coco_json(json_file: str | Path, images_dir: str | Path) -> tuple[list[Annotation], list[str]]:
    """Parse one COCO annotation file; returns the annotations and the category names by id order."""
    json_file, images_dir = Path(json_file), Path(images_dir)
    try:
        data = json.loads(json_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise ValueError(f"{json_file}: cannot read COCO JSON ({err})") from err
    for key in ("images", "annotations", "categories"):
        if key not in data:
            raise ValueError(f"{json_file}: key {key!r} is missing")
    cats = {c["id"]: c["name"] for c in data["categories"]}
    anns: dict[int, Annotation] = {}
    for im in data["images"]:
        anns[im["id"]] = Annotation(images_dir / im["file_name"], int(im["width"]), int(im["height"]))
    for a in data["annotations"]:
        if a.get("iscrowd", 0):
            continue
        if a["image_id"] not in anns:
            raise ValueError(f"{json_file}: annotation {a.get('id')} refers to unknown image {a['image_id']}")
        x, y, w, h = (float(v) for v in a["bbox"])
        anns[a["image_id"]].objects.append(Object(cats[a["category_id"]], "box", (x, y, x + w, y + h)))
    return list(anns.values()), [cats[k] for k in sorted(cats)]


def convert_coco(
    out_dir: str | Path,
    splits: Mapping[str, tuple[str | Path, str | Path]],
    names: list[str] | None = None,
    class_map: Mapping[str, str | None] | None = None,
    image_mode: str = "copy",
) -> Path:
    """Convert COCO splits ``{split: (annotation_json, images_dir)}`` to a YOLO dataset.

    ``names`` defaults to the first file's categories (in id order, mapped through
    ``class_map``); returns the path of the written ``data.yaml``.
    """
    parsed, default_names = {}, None
    for split, (json_file, images_dir) in splits.items():
        parsed[split], cat_names = read_coco_json(json_file, images_dir)
        default_names = default_names or cat_names
    if names is None and default_names is not None:
        mapping = dict(class_map or {})
        names = list(dict.fromkeys(n for n in (mapping.get(c, c) for c in default_names) if n is not None))
    return write_yolo_dataset(out_dir, parsed, "detect", names, class_map, image_mode)
