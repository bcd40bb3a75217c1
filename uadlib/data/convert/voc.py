"""Pascal VOC XML (and its oriented variants) -> YOLO / YOLO-OBB.

Objects may carry any of:

- ``<bndbox>`` xmin ymin xmax ymax: VOC's 1-based inclusive pixel indices, so the box spans
  ``[xmin - 1, xmax]`` in edge coordinates (``one_based=False`` for tools that write 0-based);
- ``<robndbox>`` cx cy w h angle (roLabelImg, used for paper 004's landing set): a rotated box,
  angle in radians turning the width axis from +x towards +y (clockwise on screen);
- ``<polygon>`` x1 y1 ... x4 y4 (DroneVehicle): four corners in pixels.

The XML is parsed with ``xml.etree.ElementTree`` (no entity expansion of external resources,
but do not feed it untrusted files: it has no defence against entity bombs).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..labels import IMAGE_SUFFIXES
from .common import Annotation, Object, image_size, write_yolo_dataset


def _num(node, tag: str, file: Path) -> float:
    el = node.find(tag)
    if el is None or el.text is None:
        raise ValueError(f"{file}: <{node.tag}> lacks <{tag}>")
    return float(el.text)


def _find_image(xml_file: Path, filename: str | None, images_dir: Path) -> Path:
    if filename:
        cand = images_dir / Path(filename).name
        if cand.is_file():
            return cand
    for suffix in IMAGE_SUFFIXES:  # <filename> missing or without its suffix: match the XML stem
        cand = images_dir / (xml_file.stem + suffix)
        if cand.is_file():
            return cand
    raise FileNotFoundError(f"{xml_file}: image {filename or xml_file.stem} not found in {images_dir}")


def _object(obj, file: Path, one_based: bool) -> Object | None:
    name = (obj.findtext("name") or "").strip()
    if not name:
        raise ValueError(f"{file}: <object> without <name>")
    if (rb := obj.find("robndbox")) is not None:
        cx, cy, w, h, a = (_num(rb, t, file) for t in ("cx", "cy", "w", "h", "angle"))
        c, s = math.cos(a), math.sin(a)
        pts = []
        for sw, sh in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            pts += [cx + sw * w / 2 * c - sh * h / 2 * s, cy + sw * w / 2 * s + sh * h / 2 * c]
        return Object(name, "poly", tuple(pts))
    if (pg := obj.find("polygon")) is not None:
        return Object(name, "poly", tuple(_num(pg, f"{a}{i}", file) for i in range(1, 5) for a in "xy"))
    if (bb := obj.find("bndbox")) is not None:
        x1, y1, x2, y2 = (_num(bb, t, file) for t in ("xmin", "ymin", "xmax", "ymax"))
        off = 1.0 if one_based else 0.0
        return Object(name, "box", (x1 - off, y1 - off, x2, y2))
    return None


def read_voc_xml(
    xml_file: str | Path, images_dir: str | Path, skip_difficult: bool = False, one_based: bool = True
) -> Annotation:
    """Parse one VOC-style XML file into an :class:`Annotation` (image found in ``images_dir``)."""
    xml_file, images_dir = Path(xml_file), Path(images_dir)
    try:
        root = ET.parse(xml_file).getroot()
    except ET.ParseError as err:
        raise ValueError(f"{xml_file}: not valid XML ({err})") from err
    image = _find_image(xml_file, root.findtext("filename"), images_dir)
    size = root.find("size")
    width, height = (size.findtext("width"), size.findtext("height")) if size is not None else (None, None)
    if width and height:
        w, h = int(float(width)), int(float(height))
    else:
        w, h = 0, 0
    if w <= 0 or h <= 0:  # some tools write 0 x 0: measure the image
        w, h = image_size(image)
    objects = []
    for obj in root.iter("object"):
        if skip_difficult and (obj.findtext("difficult") or "0").strip() == "1":
            continue
        o = _object(obj, xml_file, one_based)
        if o is not None:
            objects.append(o)
    return Annotation(image, w, h, objects)


def convert_voc(
    voc_root: str | Path,
    out_dir: str | Path,
    task: str = "detect",
    names: list[str] | None = None,
    splits: Mapping[str, Sequence[str]] | str | None = None,
    class_map: Mapping[str, str | None] | None = None,
    skip_difficult: bool = False,
    one_based: bool = True,
    image_mode: str = "copy",
    annotations: str = "Annotations",
    images: str = "JPEGImages",
) -> Path:
    """Convert a VOC-layout folder (``Annotations/*.xml``, ``JPEGImages/``) to a YOLO dataset.

    Args:
        voc_root: folder holding ``annotations`` and ``images`` subfolders (names configurable).
        out_dir: output dataset folder; returns the path of its ``data.yaml``.
        task: ``"detect"`` or ``"obb"`` (use ``"obb"`` for roLabelImg / DroneVehicle polygons).
        names: class list (default: every name found, sorted); other classes are skipped.
        splits: ``{split: [image ids]}``, or one split name for every annotation; default:
            ``ImageSets/Main/{train,val,test}.txt`` where present, else every annotation into
            ``train``. Converting several folders into one ``out_dir`` adds their splits up.
        class_map: renames / merges (``{"van": "vehicle"}``); ``None`` as a value drops a class.
        skip_difficult: leave out objects marked ``<difficult>1``.
    """
    voc_root = Path(voc_root)
    ann_dir, img_dir = voc_root / annotations, voc_root / images
    if not ann_dir.is_dir():
        raise FileNotFoundError(f"{ann_dir} does not exist (expected VOC layout: {annotations}/*.xml)")
    if isinstance(splits, str):
        splits = {splits: sorted(p.stem for p in ann_dir.glob("*.xml"))}
    if splits is None:
        sets = voc_root / "ImageSets" / "Main"
        splits = {
            s: (sets / f"{s}.txt").read_text().split()
            for s in ("train", "val", "test")
            if (sets / f"{s}.txt").is_file()
        }
        if not splits:
            splits = {"train": sorted(p.stem for p in ann_dir.glob("*.xml"))}
    parsed = {
        split: [read_voc_xml(ann_dir / f"{i}.xml", img_dir, skip_difficult, one_based) for i in ids]
        for split, ids in splits.items()
    }
    return write_yolo_dataset(out_dir, parsed, task, names, class_map, image_mode)
