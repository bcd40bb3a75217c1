"""Label files that disagree with the dataset YAML: a byte-order mark, class ids beyond ``names``."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from uadlib.data import YOLODataset
from uadlib.data.labels import read_label_file


def _img(path, h=40, w=60):
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.full((h, w, 3), 100, np.uint8))
    return path


@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-8"])
def test_a_byte_order_mark_keeps_the_first_box(tmp_path, encoding):
    path = tmp_path / "a.txt"
    path.write_text("0 0.5 0.5 0.2 0.2\n1 0.3 0.3 0.1 0.1\n", encoding=encoding)
    labels, problems = read_label_file(path, nc=2)
    assert labels[:, 0].tolist() == [0.0, 1.0] and problems == []


@pytest.mark.parametrize("cache", [False, True])
def test_classes_beyond_names_give_one_summary_warning(tmp_path, capsys, cache):
    img_dir, lab_dir = tmp_path / "images" / "train", tmp_path / "labels" / "train"
    lab_dir.mkdir(parents=True)
    for i in range(4):  # labels of a 10-class set under a 2-class YAML
        _img(img_dir / f"{i}.png")
        (lab_dir / f"{i}.txt").write_text(f"{i + 3} 0.5 0.5 0.2 0.2\n1 0.3 0.3 0.1 0.1\n{i + 5} 0.6 0.6 0.1 0.1\n")
    for _ in range(2 if cache else 1):  # from the label cache too
        with pytest.warns(UserWarning) as record:
            ds = YOLODataset(img_dir, imgsz=64, nc=2, cache_labels=cache)
        mismatch = [str(w.message) for w in record if "beyond the dataset YAML" in str(w.message)]
        assert len(mismatch) == 1  # one summary, not one per line
        assert "8 label line(s)" in mismatch[0] and "highest id 8" in mismatch[0]
        assert "highest id 8" in capsys.readouterr().out  # in the printed summary as well
        assert sum(len(lab["cls"]) for lab in ds.labels) == 4  # the class-1 boxes are kept


def test_no_warning_when_the_classes_agree(tmp_path, recwarn):
    img_dir, lab_dir = tmp_path / "images" / "train", tmp_path / "labels" / "train"
    lab_dir.mkdir(parents=True)
    _img(img_dir / "a.png")
    (lab_dir / "a.txt").write_text("1 0.5 0.5 0.2 0.2\n-1 0.3 0.3 0.1 0.1\n")  # a negative id: not a YAML mismatch
    YOLODataset(img_dir, imgsz=64, nc=2, cache_labels=False)
    assert not [w for w in recwarn if "beyond the dataset YAML" in str(w.message)]
