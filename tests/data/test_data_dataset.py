"""YOLODataset: the sample and batch contract, rect mode, mosaic switch, mixup and the label cache."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
import torch

from uadlib.data import YOLODataset
from uadlib.data.cache import cache_path, load_cache
from uadlib.data.dataset_yaml import img2label_paths

BOXES = [(10, 20, 50, 70), (70, 5, 120, 30), (0, 60, 30, 96), (40, 40, 90, 90)]


def test_sample_contract(rect_dataset):
    ds = YOLODataset(rect_dataset(BOXES), imgsz=64, augment=True, verbose=False, cache_labels=False)
    s = ds[0]
    assert set(s) == {"img", "cls", "bboxes", "im_file", "ori_shape", "ratio_pad"}
    assert s["img"].dtype == torch.uint8 and s["img"].shape == (3, 64, 64)
    assert s["cls"].dtype == torch.float32 and s["cls"].shape[1] == 1
    assert s["bboxes"].dtype == torch.float32 and s["bboxes"].shape[1] == 4
    assert ((s["bboxes"] >= 0) & (s["bboxes"] <= 1)).all()
    assert s["ori_shape"] == (96, 128)


def test_image_is_rgb(rect_dataset):
    ds = YOLODataset(rect_dataset([(0, 0, 128, 96)]), imgsz=32, verbose=False, cache_labels=False)
    px = ds[0]["img"][:, 16, 16].tolist()
    assert px == [255, 0, 0]  # drawn as BGR (0, 0, 255): red


def test_labels_attribute_holds_original_normalised_labels(rect_dataset):
    ds = YOLODataset(rect_dataset(BOXES), imgsz=64, verbose=False, cache_labels=False)
    lab = ds.labels[1]
    x1, y1, x2, y2 = BOXES[1]
    np.testing.assert_allclose(
        lab["bboxes"][0], [(x1 + x2) / 256, (y1 + y2) / 192, (x2 - x1) / 128, (y2 - y1) / 96], atol=1e-5
    )
    assert lab["cls"].shape == (1, 1) and lab["cls"][0, 0] == 1 and lab["ori_shape"] == (96, 128)
    assert lab["im_file"] == ds.im_files[1]


def test_collate(rect_dataset):
    ds = YOLODataset(rect_dataset(BOXES[:3]), imgsz=64, verbose=False, cache_labels=False)
    (ds.labels[1]["cls"], ds.labels[1]["bboxes"]) = (np.zeros((0, 1), np.float32), np.zeros((0, 4), np.float32))
    batch = YOLODataset.collate_fn([ds[i] for i in range(3)])
    assert batch["img"].shape == (3, 3, 64, 64) and batch["img"].dtype == torch.uint8
    assert batch["batch_idx"].tolist() == [0.0, 2.0]  # image 1 has no boxes
    assert batch["cls"].shape == (2, 1) and batch["bboxes"].shape == (2, 4)
    assert batch["cls"].tolist() == [[0.0], [2.0]]
    assert len(batch["im_file"]) == len(batch["ori_shape"]) == len(batch["ratio_pad"]) == 3


def test_close_mosaic_switches_off_mosaic_and_mixup(rect_dataset):
    big = [(5, 5, 120, 90)] * 4  # every image one large box: a mosaic shows several
    ds = YOLODataset(
        rect_dataset(big),
        imgsz=64,
        augment=True,
        verbose=False,
        cache_labels=False,
        hyp=dict(mosaic=1.0, mixup=0.5, scale=0.0, translate=0.0),
    )
    assert max(len(ds[i % 4]["cls"]) for i in range(8)) > 1
    ds.close_mosaic()
    assert not ds.mosaic_enabled
    assert max(len(ds[i % 4]["cls"]) for i in range(12)) == 1


def test_mixup_adds_the_second_samples_boxes(rect_dataset):
    ds = YOLODataset(
        rect_dataset([(5, 5, 120, 90)] * 4),
        imgsz=64,
        augment=True,
        verbose=False,
        cache_labels=False,
        hyp=dict(mosaic=0.0, mixup=1.0, scale=0.0, translate=0.0),
    )
    assert all(len(ds[i]["cls"]) == 2 for i in range(4))


def test_rect_mode_batch_shapes(rect_dataset, tmp_path):
    paths = rect_dataset(BOXES, shape=(96, 128)) + rect_dataset(BOXES[:2], shape=(128, 64), root=tmp_path / "b")
    ds = YOLODataset(paths, imgsz=64, rect=True, batch_size=2, stride=32, verbose=False, cache_labels=False)
    aspects = ds.shapes[:, 0] / ds.shapes[:, 1]
    assert (np.diff(aspects) >= 0).all()  # sorted by aspect ratio
    shapes = [tuple(ds[i]["img"].shape[1:]) for i in range(len(ds))]
    for b in range(len(ds.batch_shapes)):
        assert len(set(shapes[2 * b : 2 * b + 2])) == 1
        assert all(v % 32 == 0 for v in shapes[2 * b])
    assert shapes[-1] == (96, 64)  # portrait 128 x 64 at long side 64 -> 64 x 32, + pad, stride 32
    assert shapes[0] == (64, 96)  # landscape 96 x 128 -> 48 x 64 (+ half a stride) -> 64 x 96


def test_obb_eval_boxes_map_back_to_labels(obb_dataset):
    rects = [(64, 50, 50, 22, 0.4), (40, 70, 36, 30, 1.2)]
    ds = YOLODataset(obb_dataset(rects, shape=(128, 96)), imgsz=64, task="obb", verbose=False, cache_labels=False)
    for i, (cx, cy, w, h, _) in enumerate(rects):
        s = ds[i]
        (gh, gw), (px, py) = s["ratio_pad"]
        b = s["bboxes"][0].numpy().astype(np.float64) * 64
        np.testing.assert_allclose([(b[0] - px) / gw, (b[1] - py) / gh], [cx, cy], atol=0.05)
        np.testing.assert_allclose(sorted([b[2] / gw, b[3] / gh]), sorted([w, h]), atol=0.05)
        lab = ds.labels[i]["bboxes"][0]
        assert 0 <= lab[4] < np.pi / 2
        np.testing.assert_allclose(lab[:2] * [96, 128], [cx, cy], atol=0.01)


def test_bad_arguments(rect_dataset):
    paths = rect_dataset(BOXES[:1])
    with pytest.raises(ValueError, match="task must be"):
        YOLODataset(paths, task="segment", verbose=False)
    with pytest.raises(KeyError, match="did you mean 'fliplr'"):
        YOLODataset(paths, hyp={"flip_lr": 0.5}, verbose=False)
    with pytest.raises(ValueError, match="probability"):
        YOLODataset(paths, hyp={"mosaic": 2.0}, verbose=False)
    YOLODataset(paths, hyp={"lr0": 0.01, "box": 7.5}, verbose=False)  # a trainer's other keys are ignored
    with pytest.warns(UserWarning, match="perspective"):
        YOLODataset(paths, hyp={"perspective": 0.001}, verbose=False)


def test_single_cls_relabels_all_classes(rect_dataset):
    ds = YOLODataset(rect_dataset(BOXES), imgsz=64, nc=1, single_cls=True, verbose=False, cache_labels=False)
    assert [int(lab["cls"][0, 0]) for lab in ds.labels] == [0, 0, 0, 0]
    assert ds.report.counts == {}
    assert ds[3]["cls"].tolist() == [[0.0]]


def test_label_cache_hit_and_invalidation(rect_dataset, capsys):
    paths = rect_dataset(BOXES)
    first = YOLODataset(paths, imgsz=64)
    assert not first.from_cache
    cache = cache_path(img2label_paths(paths))
    assert cache.is_file() and cache.name == "train.cache.npz"
    with np.load(cache, allow_pickle=False) as npz:  # plain arrays: loads without pickle
        assert "labels" in npz.files
    second = YOLODataset(paths, imgsz=64)
    assert second.from_cache
    assert "from the label cache" in capsys.readouterr().out
    np.testing.assert_array_equal(
        np.concatenate([x["bboxes"] for x in first.labels]), np.concatenate([x["bboxes"] for x in second.labels])
    )
    label = img2label_paths(paths)[0]
    label.write_text("3 0.5 0.5 0.25 0.25\n")
    os.utime(label, ns=(time.time_ns(), time.time_ns() + 10**9))  # a visibly newer mtime
    third = YOLODataset(paths, imgsz=64, verbose=False)
    assert not third.from_cache
    assert third.labels[0]["cls"][0, 0] == 3
    assert YOLODataset(paths, imgsz=64, verbose=False).from_cache
    # a different task or class count is a different scan
    assert not YOLODataset(paths, imgsz=64, nc=2, verbose=False).from_cache


def test_cache_rejects_foreign_file(rect_dataset):
    paths = rect_dataset(BOXES[:1])
    cache = cache_path(img2label_paths(paths))
    cache.write_bytes(b"not an npz")
    assert load_cache(cache, "x") is None
    assert not YOLODataset(paths, imgsz=64, verbose=False).from_cache
    assert load_cache(cache, "wrong-hash") is None
