"""Bad input never stops a dataset: every corrupt-input kind is fixed or skipped, and reported."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from uadlib.data import YOLODataset
from uadlib.data.labels import parse_label_text, verify_image


def _img(path, h=40, w=60):
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.full((h, w, 3), 100, np.uint8))
    return path


def test_parse_detect_rules_by_hand():
    text = "\n".join(
        [
            "0 0.5 0.5 0.2 0.4",  # fine
            "0 0.5 0.5 0.2 0.4",  # duplicate
            "1 0.99 0.5 0.04 0.2",  # x2 = 1.01: clipped to 1 -> cx 0.985, w 0.03
            "2 0.5 0.5 0.2",  # 4 columns
            "x 0.5 0.5 0.2 0.2",  # non-numeric
            "1 nan 0.5 0.2 0.2",  # non-finite
            "1.5 0.5 0.5 0.2 0.2",  # non-integer class
            "-1 0.5 0.5 0.2 0.2",  # negative class
            "7 0.5 0.5 0.2 0.2",  # class >= nc
            "0 1.5 0.5 0.2 0.2",  # far out
            "0 0.5 0.5 0.0 0.2",  # zero width
            "3 0.1 0.1 0.3 0.1 0.3 0.3",  # a polygon: its hull x 0.1..0.3, y 0.1..0.3
            "",
        ]
    )
    labels, problems = parse_label_text(text, "detect", nc=4)
    kinds = sorted(k for k, _ in problems)
    assert kinds == sorted(
        [
            "duplicate",
            "clipped",
            "wrong_columns",
            "non_numeric",
            "non_numeric",
            "bad_class",
            "bad_class",
            "bad_class",
            "out_of_bounds",
            "degenerate",
        ]
    )
    np.testing.assert_allclose(
        labels, [[0, 0.5, 0.5, 0.2, 0.4], [1, 0.985, 0.5, 0.03, 0.2], [3, 0.2, 0.2, 0.2, 0.2]], atol=1e-6
    )


def test_parse_obb_rules_by_hand():
    text = "\n".join(
        [
            "0 0.1 0.1 0.3 0.1 0.3 0.2 0.1 0.2",
            "1 -0.02 0.1 0.3 0.1 0.3 0.2 -0.02 0.2",  # slightly out: kept as is for rotated boxes
            "1 0.1 0.1 0.3 0.1 0.3 0.2",  # 7 columns
            "0 0.5 0.5 0.5 0.5 0.5 0.5 0.5 0.5",  # zero area
            "0 0.1 0.1 2.3 0.1 0.3 0.2 0.1 0.2",  # far out
        ]
    )
    labels, problems = parse_label_text(text, "obb", nc=2)
    assert sorted(k for k, _ in problems) == ["degenerate", "out_of_bounds", "wrong_columns"]
    assert labels.shape == (2, 9) and labels[1, 1] == pytest.approx(-0.02)


def test_verify_image_kinds(tmp_path):
    good = _img(tmp_path / "good.jpg")
    assert verify_image(good) == ((40, 60), "")
    data = good.read_bytes()
    (tmp_path / "trunc.jpg").write_bytes(data[: len(data) // 2])
    assert verify_image(tmp_path / "trunc.jpg")[0] is None
    (tmp_path / "junk.png").write_bytes(b"\x89PNG not really")
    assert verify_image(tmp_path / "junk.png") == (None, "cannot be decoded")
    assert "too small" in verify_image(_img(tmp_path / "tiny.png", 5, 5))[1]
    (tmp_path / "empty.jpg").write_bytes(b"")
    assert verify_image(tmp_path / "empty.jpg") == (None, "empty file")
    assert verify_image(tmp_path / "absent.jpg")[0] is None


def test_dataset_survives_every_kind_and_reports_once(tmp_path, capsys):
    img_dir, lab_dir = tmp_path / "images" / "train", tmp_path / "labels" / "train"
    lab_dir.mkdir(parents=True)
    cases = {
        "good": "0 0.5 0.5 0.2 0.2",
        "dup": "0 0.5 0.5 0.2 0.2\n0 0.5 0.5 0.2 0.2",
        "cols": "0 0.5 0.5 0.2\n1 0.3 0.3 0.1 0.1",
        "nonnum": "0 0.5 abc 0.2 0.2",
        "cls": "9 0.5 0.5 0.2 0.2",
        "clip": "0 0.98 0.5 0.06 0.2",
        "far": "0 0.5 3.0 0.2 0.2",
        "zero": "0 0.5 0.5 0.0 0.2",
        "empty": "",
    }
    for stem, text in cases.items():
        _img(img_dir / f"{stem}.png")
        (lab_dir / f"{stem}.txt").write_text(text)
    _img(img_dir / "nolabel.png")
    (img_dir / "broken.jpg").write_bytes(b"\xff\xd8\xff garbage")
    ds = YOLODataset(img_dir, imgsz=64, nc=2, cache_labels=False)
    out = capsys.readouterr().out
    assert out.count("11 images, 10 usable") == 1
    assert ds.report.counts == {
        "corrupt_image": 1,
        "missing_label": 1,
        "empty_label": 1,
        "wrong_columns": 1,
        "non_numeric": 1,
        "bad_class": 1,
        "clipped": 1,
        "out_of_bounds": 1,
        "degenerate": 1,
        "duplicate": 1,
    }
    for name in (
        "broken.jpg",
        "nolabel.png",
        "empty.png",  # background images: named by the image, on one line
        "cols.txt",
        "nonnum.txt",
        "cls.txt",
        "clip.txt",
        "far.txt",
        "zero.txt",
        "dup.txt",
    ):
        assert name in out
    assert ds.report.files("corrupt_image") == [str(img_dir / "broken.jpg")]
    assert len(ds) == 10 and not any("broken" in f for f in ds.im_files)
    counts = {f.split("/")[-1].split(".")[0]: len(lab["cls"]) for f, lab in zip(ds.im_files, ds.labels)}
    assert counts == {
        "clip": 1,
        "cls": 0,
        "cols": 1,
        "dup": 1,
        "empty": 0,
        "far": 0,
        "good": 1,
        "nolabel": 0,
        "nonnum": 0,
        "zero": 0,
    }
    for i in range(len(ds)):  # every image, background ones included, yields a sample
        s = ds[i]
        assert s["bboxes"].shape == (counts[s["im_file"].split("/")[-1].split(".")[0]], 4)
    assert capsys.readouterr().out == ""  # the summary is printed once, at construction


def test_all_images_unusable_raises_with_summary(tmp_path):
    img_dir = tmp_path / "images"
    img_dir.mkdir()
    (img_dir / "a.jpg").write_bytes(b"nope")
    with pytest.raises(ValueError, match="none of the 1 images is usable"):
        YOLODataset([img_dir / "a.jpg"], verbose=False, cache_labels=False)


def test_image_broken_after_scan_is_replaced(tmp_path, recwarn):
    paths = [_img(tmp_path / "images" / f"{i}.png") for i in range(3)]
    for p in paths:
        (tmp_path / "labels").mkdir(exist_ok=True)
        (tmp_path / "labels" / f"{p.stem}.txt").write_text("0 0.5 0.5 0.2 0.2\n")
    ds = YOLODataset(paths, imgsz=32, verbose=False, cache_labels=False)
    paths[0].write_bytes(b"broken now")
    s = ds[0]
    assert s["im_file"] != str(paths[0])
    assert ds.report.counts["load_failed"] >= 1
    assert any("failed to load" in str(w.message) for w in recwarn)
