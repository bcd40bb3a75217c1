"""Converters on annotation files written here, checked against hand-computed YOLO labels."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from uadlib.data import YOLODataset, load_dataset_yaml
from uadlib.data.convert import convert_coco, convert_dota, convert_kitti, convert_visdrone, convert_voc


def _img(path: Path, w: int, h: int) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.zeros((h, w, 3), np.uint8))
    return path


def _rows(label_file: Path) -> np.ndarray:
    return np.array([[float(v) for v in line.split()] for line in label_file.read_text().splitlines()])


VOC_XML = """<annotation><filename>{name}</filename><size><width>200</width><height>100</height><depth>3</depth></size>
{objects}</annotation>"""
BND = (
    "<object><name>{n}</name><difficult>{d}</difficult><bndbox><xmin>{a}</xmin><ymin>{b}</ymin>"
    "<xmax>{c}</xmax><ymax>{e}</ymax></bndbox></object>"
)


def test_voc_boxes_splits_names_and_difficult(tmp_path):
    voc = tmp_path / "VOC"
    for stem in ("a", "b"):
        _img(voc / "JPEGImages" / f"{stem}.jpg", 200, 100)
    objs_a = BND.format(n="dog", d=0, a=11, b=21, c=60, e=80) + BND.format(n="cat", d=1, a=1, b=1, c=200, e=100)
    (voc / "Annotations").mkdir()
    (voc / "Annotations" / "a.xml").write_text(VOC_XML.format(name="a.jpg", objects=objs_a))
    (voc / "Annotations" / "b.xml").write_text(
        VOC_XML.format(name="b.jpg", objects=BND.format(n="cat", d=0, a=101, b=51, c=150, e=100))
    )
    (voc / "ImageSets" / "Main").mkdir(parents=True)
    (voc / "ImageSets" / "Main" / "train.txt").write_text("a\n")
    (voc / "ImageSets" / "Main" / "val.txt").write_text("b\n")
    yml = convert_voc(voc, tmp_path / "out", skip_difficult=True)
    d = load_dataset_yaml(yml)
    assert d["names"] == ["cat", "dog"] and len(d["train"]) == 1 and len(d["val"]) == 1
    # dog: 1-based pixels 11..60 -> edges [10, 60] x [20, 80] of a 200 x 100 image
    np.testing.assert_allclose(_rows(tmp_path / "out/labels/train/a.txt"), [[1, 35 / 200, 50 / 100, 50 / 200, 0.6]])
    np.testing.assert_allclose(_rows(tmp_path / "out/labels/val/b.txt"), [[0, 125 / 200, 0.75, 0.25, 0.5]])
    ds = YOLODataset(d["train"], imgsz=64, verbose=False, cache_labels=False)
    assert ds.report.counts == {}


def test_voc_split_by_split_conversion_adds_up(tmp_path):
    for split, n in (("train", 2), ("val", 1)):
        root = tmp_path / split
        (root / "Annotations").mkdir(parents=True)
        for i in range(n):
            _img(root / "JPEGImages" / f"{split}{i}.jpg", 200, 100)
            (root / "Annotations" / f"{split}{i}.xml").write_text(
                VOC_XML.format(name=f"{split}{i}.jpg", objects=BND.format(n="car", d=0, a=1, b=1, c=20, e=20))
            )
        yml = convert_voc(root, tmp_path / "out", splits=split, names=["car"])
    d = load_dataset_yaml(yml)
    assert len(d["train"]) == 2 and len(d["val"]) == 1


def test_voc_rotated_and_polygon_to_obb(tmp_path):
    voc = tmp_path / "rot"
    _img(voc / "JPEGImages" / "p.png", 100, 100)
    rob = (
        "<object><name>mark</name><robndbox><cx>50</cx><cy>40</cy><w>20</w><h>10</h>"
        f"<angle>{np.pi / 2}</angle></robndbox></object>"
    )
    poly = (
        "<object><name>vehicle</name><polygon><x1>10</x1><y1>10</y1><x2>30</x2><y2>10</y2><x3>30</x3>"
        "<y3>20</y3><x4>10</x4><y4>20</y4></polygon></object>"
    )
    (voc / "Annotations").mkdir()
    (voc / "Annotations" / "p.xml").write_text(VOC_XML.replace("200", "100").format(name="p.png", objects=rob + poly))
    yml = convert_voc(voc, tmp_path / "out", task="obb", names=["vehicle", "mark"])
    rows = _rows(tmp_path / "out/labels/train/p.txt")
    assert rows[:, 0].tolist() == [1, 0]
    # the 20 x 10 box turned by 90 deg spans x 45..55, y 30..50
    mark = rows[0, 1:].reshape(4, 2) * 100
    np.testing.assert_allclose(sorted(set(np.round(mark[:, 0], 4))), [45, 55], atol=1e-4)
    np.testing.assert_allclose(sorted(set(np.round(mark[:, 1], 4))), [30, 50], atol=1e-4)
    np.testing.assert_allclose(rows[1, 1:], np.array([10, 10, 30, 10, 30, 20, 10, 20]) / 100)
    ds = YOLODataset(load_dataset_yaml(yml)["train"], imgsz=100, task="obb", verbose=False, cache_labels=False)
    np.testing.assert_allclose(ds.labels[0]["bboxes"][1], [0.2, 0.15, 0.2, 0.1, 0.0], atol=1e-5)


def test_coco_categories_with_gaps_and_crowd(tmp_path):
    _img(tmp_path / "imgs" / "x.jpg", 100, 50)
    coco = {
        "images": [{"id": 7, "file_name": "x.jpg", "width": 100, "height": 50}],
        "categories": [{"id": 3, "name": "car"}, {"id": 1, "name": "person"}],
        "annotations": [
            {"id": 1, "image_id": 7, "category_id": 3, "bbox": [10, 5, 20, 10], "iscrowd": 0},
            {"id": 2, "image_id": 7, "category_id": 1, "bbox": [0, 0, 100, 50], "iscrowd": 1},
            {"id": 3, "image_id": 7, "category_id": 1, "bbox": [90, 40, 20, 20], "iscrowd": 0},
        ],
    }
    (tmp_path / "ann.json").write_text(json.dumps(coco))
    yml = convert_coco(tmp_path / "out", {"train": (tmp_path / "ann.json", tmp_path / "imgs")})
    assert load_dataset_yaml(yml)["names"] == ["person", "car"]  # category id order 1, 3
    rows = _rows(tmp_path / "out/labels/train/x.txt")
    # car [10, 5, 20, 10] -> centre (20, 10); person cut by the border to x 90..100, y 40..50
    np.testing.assert_allclose(rows, [[1, 0.2, 0.2, 0.2, 0.2], [0, 0.95, 0.9, 0.1, 0.2]])


def test_coco_class_map_merges(tmp_path):
    _img(tmp_path / "imgs" / "x.jpg", 10, 10)
    coco = {
        "images": [{"id": 1, "file_name": "x.jpg", "width": 10, "height": 10}],
        "categories": [{"id": 1, "name": "car"}, {"id": 2, "name": "van"}, {"id": 3, "name": "tree"}],
        "annotations": [{"id": i, "image_id": 1, "category_id": i, "bbox": [1, 1, 2, 2]} for i in (1, 2, 3)],
    }
    (tmp_path / "a.json").write_text(json.dumps(coco))
    yml = convert_coco(
        tmp_path / "o", {"train": (tmp_path / "a.json", tmp_path / "imgs")}, class_map={"van": "car", "tree": None}
    )
    assert load_dataset_yaml(yml)["names"] == ["car"]
    assert _rows(tmp_path / "o/labels/train/x.txt")[:, 0].tolist() == [0, 0]


def test_dota(tmp_path):
    root = tmp_path / "DOTA"
    _img(root / "train" / "images" / "P0001.png", 200, 100)
    (root / "train" / "labelTxt").mkdir(parents=True)
    (root / "train" / "labelTxt" / "P0001.txt").write_text(
        "imagesource:GoogleEarth\ngsd:0.15\n"
        "20 10 60 10 60 30 20 30 small-vehicle 0\n"
        "100 50 120 50 120 70 100 70 plane 1\n"
    )
    yml = convert_dota(root, tmp_path / "out", skip_difficult=True)
    d = load_dataset_yaml(yml)
    assert d["names"] == ["small-vehicle"] and d["val"] is None
    np.testing.assert_allclose(
        _rows(tmp_path / "out/labels/train/P0001.txt"), [[0, 0.1, 0.1, 0.3, 0.1, 0.3, 0.3, 0.1, 0.3]]
    )
    (root / "train" / "labelTxt" / "P0001.txt").write_text("1 2 3 small-vehicle\n")
    with pytest.raises(ValueError, match="P0001.txt:1"):
        convert_dota(root, tmp_path / "out2")


def test_kitti_and_visdrone(tmp_path):
    kitti = tmp_path / "kitti" / "training"
    for i in range(10):
        _img(kitti / "image_2" / f"{i:06d}.png", 100, 50)
        (kitti / "label_2").mkdir(parents=True, exist_ok=True)
        (kitti / "label_2" / f"{i:06d}.txt").write_text(
            "Car 0.0 0 -1.5 10.0 5.0 30.0 25.0 1.5 1.6 3.9 1 1 10 0\nDontCare -1 -1 -10 0 0 5 5 -1 -1 -1 -1 -1 -1 -1\n"
        )
    yml = convert_kitti(tmp_path / "kitti", tmp_path / "k", val_fraction=0.3, seed=1)
    d = load_dataset_yaml(yml)
    assert len(d["train"]) + len(d["val"]) == 10 and d["names"][0] == "Car"
    np.testing.assert_allclose(
        _rows(tmp_path / "k/labels" / d["train"][0].parent.name / (d["train"][0].stem + ".txt")),
        [[0, 0.2, 0.3, 0.2, 0.4]],
    )
    vis = tmp_path / "VisDrone2019-DET-val"
    _img(vis / "images" / "0001.jpg", 100, 100)
    (vis / "annotations").mkdir()
    (vis / "annotations" / "0001.txt").write_text("10,20,30,40,1,4,0,0\n0,0,5,5,0,0,0,0\n50,50,10,10,1,11,0,0\n")
    yml = convert_visdrone({"val": vis}, tmp_path / "v")
    assert load_dataset_yaml(yml)["names"][3] == "car"
    np.testing.assert_allclose(_rows(tmp_path / "v/labels/val/0001.txt"), [[3, 0.25, 0.4, 0.3, 0.4]])
