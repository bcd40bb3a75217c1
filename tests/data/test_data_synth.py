"""Synthetic datasets: determinism, label validity, writers, the uad-synth command."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from uadlib.cli.synth import main as synth_main
from uadlib.data import YOLODataset, load_dataset_yaml
from uadlib.data.synth import (
    default_dataset,
    ensure_synth_dataset,
    landing_scene,
    make_landing_dataset,
    make_uad_dataset,
    uad_scene,
)
from uadlib.data.synth.common import instance_boxes


def _digest(folder):
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(folder)).encode() + p.read_bytes())
    return h.hexdigest()


def test_uad_scene_is_deterministic_and_seed_dependent():
    a = uad_scene(np.random.default_rng(5), 96)
    b = uad_scene(np.random.default_rng(5), 96)
    c = uad_scene(np.random.default_rng(6), 96)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("imgsz", [64, (96, 128)])
def test_uad_labels_valid(imgsz):
    counts = np.zeros(4)
    for seed in range(25):
        img, lab = uad_scene(np.random.default_rng(seed), imgsz)
        h, w = (imgsz, imgsz) if isinstance(imgsz, int) else imgsz
        assert img.shape == (h, w, 3) and img.dtype == np.uint8
        assert lab.dtype == np.float32 and lab.shape[1] == 5
        cls, xywh = lab[:, 0], lab[:, 1:].astype(np.float64)
        assert np.isin(cls, [0, 1, 2, 3]).all()
        assert (xywh[:, 2:] > 0).all()
        assert (xywh[:, :2] - xywh[:, 2:] / 2 >= -1e-6).all() and (xywh[:, :2] + xywh[:, 2:] / 2 <= 1 + 1e-6).all()
        counts += np.bincount(cls.astype(int), minlength=4)
    assert (counts > 0).all()  # every class occurs


def test_uad_merge_classes():
    _, lab = uad_scene(np.random.default_rng(0), 96, merge_classes=True, min_objects=10, max_objects=10)
    assert len(lab) and (lab[:, 0] == 0).all()


def test_uad_objects_draw_where_labelled():
    """Boxes sit on image structure: pixel variance inside boxes exceeds a random box's on average."""
    inside, rand = [], []
    rng = np.random.default_rng(0)
    for seed in range(15):
        img, lab = uad_scene(np.random.default_rng(seed), 128)
        g = img.astype(np.float64).mean(-1)
        for _, x, y, w, h in lab:
            x1, y1, x2, y2 = (int(v * 128) for v in (x - w / 2, y - h / 2, x + w / 2, y + h / 2))
            if x2 - x1 >= 4 and y2 - y1 >= 4:
                inside.append(g[y1:y2, x1:x2].std())
                rx, ry = rng.integers(0, 128 - (x2 - x1) + 1), rng.integers(0, 128 - (y2 - y1) + 1)
                rand.append(g[ry : ry + y2 - y1, rx : rx + x2 - x1].std())
    assert np.mean(inside) > np.mean(rand)


def test_instance_boxes_against_loop():
    rng = np.random.default_rng(1)
    idmap = np.zeros((40, 50), np.uint8)
    for k in range(1, 6):
        x, y = rng.integers(0, 45), rng.integers(0, 35)
        idmap[y : y + rng.integers(1, 6), x : x + rng.integers(1, 6)] = k
    boxes, counts = instance_boxes(idmap, 6)
    for k in range(1, 7):
        ys, xs = np.nonzero(idmap == k)
        assert counts[k - 1] == len(xs)
        if len(xs):
            assert boxes[k - 1].tolist() == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]


def test_landing_scene_labels_are_rectangles_inside_image():
    marks = 0
    for seed in range(30):
        img, lab = landing_scene(np.random.default_rng(seed), (96, 128))
        assert img.shape == (96, 128, 3) and lab.shape[1] == 9
        assert np.isin(lab[:, 0], [0, 1]).all()
        pts = lab[:, 1:].reshape(-1, 4, 2).astype(np.float64)
        assert (pts >= -1e-6).all() and (pts <= 1 + 1e-6).all()
        px = pts * [128, 96]
        e1, e2 = px[:, 1] - px[:, 0], px[:, 2] - px[:, 1]
        assert np.abs((e1 * e2).sum(-1)).max(initial=0) < 1e-2 * (
            np.linalg.norm(e1, axis=-1) * np.linalg.norm(e2, axis=-1)
        ).max(initial=1)
        marks += int((lab[:, 0] == 1).sum())
        m = lab[:, 0] == 1  # the mark is a square
        np.testing.assert_allclose(np.linalg.norm(e1[m], axis=-1), np.linalg.norm(e2[m], axis=-1), rtol=1e-3)
    assert marks >= 10


def test_writers_are_byte_identical_and_loadable(tmp_path):
    y1 = make_uad_dataset(tmp_path / "a", n_train=3, n_val=2, imgsz=64, seed=4)
    y2 = make_uad_dataset(tmp_path / "b", n_train=3, n_val=2, imgsz=64, seed=4)
    assert _digest(y1.parent) == _digest(y2.parent)
    d = load_dataset_yaml(y1)
    assert d["names"] == ["pole", "tree", "car", "person"] and len(d["train"]) == 3 and len(d["val"]) == 2
    ds = YOLODataset(d["train"], imgsz=64, nc=d["nc"], verbose=False)
    assert ds.report.counts == {} or set(ds.report.counts) <= {"empty_label"}
    yl = make_landing_dataset(tmp_path / "l", n_train=4, n_val=1, imgsz=64, seed=1)
    d = load_dataset_yaml(yl)
    assert d["names"] == ["vehicle", "mark"]
    ds = YOLODataset(d["train"], imgsz=64, task="obb", nc=2, verbose=False)
    assert set(ds.report.counts) <= {"empty_label"}
    # a larger set extends a smaller one: image j depends only on (seed, split, j)
    make_uad_dataset(tmp_path / "c", n_train=4, n_val=0, imgsz=64, seed=4)
    same = "images/train/000002.jpg"
    assert (tmp_path / "c" / same).read_bytes() == (tmp_path / "a" / same).read_bytes()


def test_ensure_reuses_regenerates_and_protects(tmp_path):
    spec = {"kind": "landing", "n_train": 2, "n_val": 1, "imgsz": 64}
    y = ensure_synth_dataset(tmp_path / "s", spec)
    stamp = y.stat().st_mtime_ns
    assert ensure_synth_dataset(tmp_path / "s", spec).stat().st_mtime_ns == stamp
    ensure_synth_dataset(tmp_path / "s", {**spec, "n_train": 3})
    assert len(list((tmp_path / "s/images/train").iterdir())) == 3
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "precious.txt").write_text("x")
    with pytest.raises(FileExistsError):
        ensure_synth_dataset(tmp_path / "mine", spec)
    assert (tmp_path / "mine" / "precious.txt").exists()
    with pytest.raises(ValueError, match="kind"):
        ensure_synth_dataset(tmp_path / "x", {"kind": "nope"})
    with pytest.raises(ValueError, match="synth"):
        ensure_synth_dataset(tmp_path / "y", {"kind": "uad", "bogus": 1, "n_train": 1, "imgsz": 64})


def test_default_dataset_uses_env_root(tmp_path, monkeypatch):
    monkeypatch.setenv("UADLIB_DATA", str(tmp_path))
    y = default_dataset("uad", n_train=2, n_val=1, imgsz=64)
    assert y == tmp_path / "synth-uad" / "data.yaml" and y.is_file()


def test_cli(tmp_path, capsys):
    assert (
        synth_main(["uad", str(tmp_path / "u"), "--n-train", "2", "--n-val", "1", "--imgsz", "64", "--merge-classes"])
        == 0
    )
    out = capsys.readouterr().out
    assert str(tmp_path / "u" / "data.yaml") in out
    assert load_dataset_yaml(tmp_path / "u" / "data.yaml")["names"] == ["obstacle"]
    assert synth_main(["landing", str(tmp_path / "l"), "--n-train", "1", "--n-val", "1", "--imgsz", "64"]) == 0
    with pytest.raises(SystemExit):
        synth_main(["landing", str(tmp_path / "m"), "--merge-classes"])
