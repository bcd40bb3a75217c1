"""The dataset YAML: path resolution, split forms, names, label paths and clear errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from uadlib.data import DatasetYAMLError, img2label_path, load_dataset_yaml
from uadlib.data.dataset_yaml import expand_path


def _images(folder: Path, n: int, prefix: str = "im") -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i in range(n):
        p = folder / f"{prefix}{i}.jpg"
        cv2.imwrite(str(p), np.zeros((16, 16, 3), np.uint8))
        out.append(p)
    return out


def test_img2label_path_replaces_last_images_component():
    assert img2label_path("/d/images/train/a.jpg") == Path("/d/labels/train/a.txt")
    assert img2label_path("/images/x/images/b.png") == Path("/images/x/labels/b.txt")
    assert img2label_path("/d/pics/c.jpeg") == Path("/d/pics/c.txt")  # no images component: alongside
    assert img2label_path("/d/images.jpg") == Path("/d/images.txt")  # the file name is never replaced


def test_folders_list_files_and_lists(tmp_path):
    root = tmp_path / "data"
    train = _images(root / "images" / "train", 3)
    val = _images(root / "images" / "val", 2)
    extra = _images(root / "images" / "extra" / "deep", 1)
    (root / "val.txt").write_text("./images/val/im0.jpg\nimages/val/im1.jpg\n\n")
    cfg_dir = tmp_path / "configs"
    cfg_dir.mkdir()
    (cfg_dir / "d.yaml").write_text(
        "path: ../data\ntrain: [images/train, images/extra]\nval: val.txt\nnames: {0: a, 1: b}\n"
    )
    d = load_dataset_yaml(cfg_dir / "d.yaml")
    assert d["path"] == root.resolve()
    assert d["train"] == sorted(train) + extra  # folders are searched recursively, sorted
    assert d["val"] == val
    assert d["test"] is None
    assert d["names"] == ["a", "b"] and d["nc"] == 2


def test_path_defaults_to_yaml_folder_and_names_list(tmp_path):
    _images(tmp_path / "images" / "train", 1)
    (tmp_path / "d.yaml").write_text("train: images/train\nval: images/train\nnames: [x]\nextra_key: 5\n")
    d = load_dataset_yaml(tmp_path / "d.yaml")
    assert d["path"] == tmp_path.resolve() and d["names"] == ["x"] and d["extra_key"] == 5


@pytest.mark.parametrize(
    "body, message",
    [
        ("train: images/train\nnames: [a]", "key 'train'.*does not exist"),
        ("train: empty\nnames: [a]", "key 'train': no images found"),
        ("train: images\n", "key 'names' is missing"),
        ("train: images\nnames: {0: a, 2: b}", "key 'names': ids must be 0..1"),
        ("train: images\nnames: 5", "key 'names': expected a list"),
        ("names: [a]", "needs a 'train' or 'val' key"),
        ("train: images\nnames: [a]\nnc: 3", "key 'nc'"),
        ("train: [images, 5]\nnames: [a]", "key 'train': expected a path"),
        ("- just a list", "mapping at the top level"),
        ("train: [unclosed", "not valid YAML"),
    ],
)
def test_errors_name_file_and_key(tmp_path, body, message):
    _images(tmp_path / "images", 1)
    (tmp_path / "empty").mkdir()
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(body)
    with pytest.raises(DatasetYAMLError, match=message) as err:
        load_dataset_yaml(cfg)
    assert str(cfg.resolve()) in str(err.value)


def test_missing_yaml(tmp_path):
    with pytest.raises(DatasetYAMLError, match="does not exist"):
        load_dataset_yaml(tmp_path / "nope.yaml")


def test_synth_key_generates_missing_data(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(
        "path: gen\ntrain: images/train\nval: images/val\nnames: [obstacle]\n"
        "synth: {kind: uad, n_train: 2, n_val: 1, imgsz: 64, merge_classes: true}\n"
    )
    d = load_dataset_yaml(cfg)
    assert len(d["train"]) == 2 and len(d["val"]) == 1 and d["names"] == ["obstacle"]
    stamp = d["train"][0].stat().st_mtime_ns
    load_dataset_yaml(cfg)  # same spec: reused, not regenerated
    assert d["train"][0].stat().st_mtime_ns == stamp


def test_path_expands_the_data_home_and_environment_variables(tmp_path, monkeypatch):
    body = "path: {}\ntrain: images/train\nnames: [obstacle]\n"
    (tmp_path / "home" / "set" / "images" / "train").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "home" / "set" / "images" / "train" / "a.jpg"), np.zeros((8, 8, 3), np.uint8))
    cfg = tmp_path / "d.yaml"
    monkeypatch.setenv("UADLIB_DATA", str(tmp_path / "home"))
    monkeypatch.setenv("SETS", str(tmp_path / "home"))
    for path in ("$UADLIB_DATA/set", "${UADLIB_DATA}/set", "$SETS/set"):
        cfg.write_text(body.format(path))
        assert load_dataset_yaml(cfg)["path"] == tmp_path / "home" / "set"
    monkeypatch.delenv("UADLIB_DATA")
    assert expand_path("$UADLIB_DATA/set") == Path.home() / ".cache" / "uadlib" / "set"
    assert expand_path("$UADLIB_DATAX/set") == Path("$UADLIB_DATAX/set")  # another variable, unset: kept
