"""The writing half shared by all converters: annotations in pixels -> a YOLO dataset folder.

Every converter parses its format into :class:`Annotation` records (image path, size, objects in
pixel coordinates) and hands them to :func:`write_yolo_dataset`, which writes::

    out/images/<split>/<image>      (copied or symlinked)
    out/labels/<split>/<stem>.txt   (YOLO ``cls cx cy w h`` or YOLO-OBB ``cls x1 y1 ... x4 y4``)
    out/data.yaml
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from uadlib.core.images import read_image


@dataclass
class Object:
    """One annotated object: ``box`` (x1, y1, x2, y2) or ``poly`` (x1, y1, ..., x4, y4), pixels."""

    name: str
    kind: str
    values: tuple[float, ...]


@dataclass
class Annotation:
    image: Path
    width: int
    height: int
    objects: list[Object] = field(default_factory=list)


def _geometry(obj: Object, task: str, w: int, h: int) -> list[float] | None:
    """Normalised label values of one object, clipped to the image; None when nothing is left."""
    v = np.asarray(obj.values, np.float64)
    if obj.kind == "box":
        corners = np.array([[v[0], v[1]], [v[2], v[1]], [v[2], v[3]], [v[0], v[3]]])
    elif obj.kind == "poly":
        corners = v.reshape(4, 2)
    else:
        raise ValueError(f"unknown object kind {obj.kind!r}")
    if task == "detect":
        x1, y1 = np.clip(corners.min(0), 0, [w, h])
        x2, y2 = np.clip(corners.max(0), 0, [w, h])
        if x2 - x1 <= 0 or y2 - y1 <= 0:
            return None
        return [(x1 + x2) / 2 / w, (y1 + y2) / 2 / h, (x2 - x1) / w, (y2 - y1) / h]
    # oriented boxes are not clipped (a cut rotated box is no longer a rectangle)
    if np.all(corners[:, 0] < 0) or np.all(corners[:, 0] > w) or np.all(corners[:, 1] < 0) or np.all(corners[:, 1] > h):
        return None
    return (corners / [w, h]).ravel().tolist()


def resolve_names(
    splits: Mapping[str, list[Annotation]], names: list[str] | None, class_map: Mapping[str, str | None] | None
) -> tuple[list[str], Mapping[str, str | None]]:
    """Final class list: ``names`` as given, else every (mapped) name found, sorted."""
    class_map = dict(class_map or {})
    if names is not None:
        return list(names), class_map
    found = {class_map.get(o.name, o.name) for anns in splits.values() for a in anns for o in a.objects}
    return sorted(n for n in found if n is not None), class_map


def _put_image(src: Path, dst: Path, mode: str) -> None:
    if dst.exists() or dst.is_symlink():
        dst.unlink()
    if mode == "copy":
        shutil.copy2(src, dst)
    elif mode == "symlink":
        os.symlink(Path(src).resolve(), dst)
    else:
        raise ValueError(f"image_mode must be 'copy' or 'symlink', got {mode!r}")


def write_yolo_dataset(
    out_dir: str | Path,
    splits: Mapping[str, list[Annotation]],
    task: str = "detect",
    names: list[str] | None = None,
    class_map: Mapping[str, str | None] | None = None,
    image_mode: str = "copy",
) -> Path:
    """Write labels, images and ``data.yaml``; returns the YAML's path.

    Args:
        splits: ``{"train": [Annotation, ...], "val": [...]}``.
        task: ``"detect"`` (polygons become their axis-aligned hull) or ``"obb"`` (boxes become
            four corners at angle 0).
        names: the class list (objects of other classes are skipped); default: all names found.
        class_map: renames before lookup (``{"van": "car"}``); mapping to None drops a class.
        image_mode: ``"copy"`` or ``"symlink"`` the images.
    """
    if task not in ("detect", "obb"):
        raise ValueError(f"task must be 'detect' or 'obb', got {task!r}")
    out = Path(out_dir)
    names, class_map = resolve_names(splits, names, class_map)
    index = {n: i for i, n in enumerate(names)}
    for split, anns in splits.items():
        (out / "images" / split).mkdir(parents=True, exist_ok=True)
        (out / "labels" / split).mkdir(parents=True, exist_ok=True)
        seen: dict[str, Path] = {}
        for ann in anns:
            stem = Path(ann.image).stem
            if stem in seen:
                raise ValueError(f"split {split!r}: {ann.image} and {seen[stem]} would share the label file {stem}.txt")
            seen[stem] = Path(ann.image)
            lines = []
            for obj in ann.objects:
                name = class_map.get(obj.name, obj.name)
                if name is None or name not in index:
                    continue
                geo = _geometry(obj, task, ann.width, ann.height)
                if geo is not None:
                    lines.append(" ".join([str(index[name])] + [f"{x:.6f}" for x in geo]))
            (out / "labels" / split / f"{stem}.txt").write_text("\n".join(lines) + ("\n" if lines else ""))
            _put_image(Path(ann.image), out / "images" / split / Path(ann.image).name, image_mode)
    return _write_yaml(out, list(splits), names)


def _write_yaml(out: Path, splits: list[str], names: list[str]) -> Path:
    """Write ``data.yaml``; splits of an earlier conversion into the same folder with the same
    classes are kept, so converting a data set split by split adds the splits up."""
    path = out / "data.yaml"
    order = ["train", "val", "test"]
    if path.is_file():
        try:
            old = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError:
            old = {}
        old_names = old.get("names")
        old_names = list(old_names.values()) if isinstance(old_names, dict) else old_names
        if old_names == names:
            splits = [s for s in old if s in order and (out / "images" / s).is_dir()] + splits
    splits = sorted(set(splits), key=lambda s: (order.index(s) if s in order else len(order), s))
    cfg = {"path": ".", **{s: f"images/{s}" for s in splits}, "names": dict(enumerate(names))}
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def image_size(path: Path) -> tuple[int, int]:
    """(width, height) of an image file (decoded with OpenCV)."""
    img = read_image(path)
    if img is None:
        raise ValueError(f"cannot read image {path}")
    return img.shape[1], img.shape[0]
