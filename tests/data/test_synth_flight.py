"""The flight-world synthetic dataset: the renderer's left views with UAD-class boxes of visible pixels."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from uadlib.cli.synth import main as synth_main
from uadlib.data import YOLODataset, load_dataset_yaml
from uadlib.data.synth import UAD_NAMES, default_dataset, ensure_synth_dataset, flight_scene, make_flight_dataset
from uadlib.data.synth import flight as flight_module
from uadlib.data.synth.flight import FLIGHT_NAMES
from uadlib.worlds import obstacles as world


def _digest(folder):
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(folder)).encode() + p.read_bytes())
    return h.hexdigest()


def test_flight_scene_is_deterministic_and_seed_dependent():
    a = flight_scene(np.random.default_rng(5), 96)
    b = flight_scene(np.random.default_rng(5), 96)
    c = flight_scene(np.random.default_rng(6), 96)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("imgsz, shape", [(96, (72, 96)), ((60, 100), (60, 100))])
def test_flight_labels_valid_and_every_class_occurs(imgsz, shape):
    counts = np.zeros(4)
    for seed in range(20):
        img, lab = flight_scene(np.random.default_rng(seed), imgsz)
        assert img.shape == (*shape, 3) and img.dtype == np.uint8
        assert lab.dtype == np.float32 and lab.shape[1] == 5
        cls, xywh = lab[:, 0], lab[:, 1:].astype(np.float64)
        assert np.isin(cls, [0, 1, 2, 3]).all()
        assert (xywh[:, 2:] > 0).all()
        assert (xywh[:, :2] - xywh[:, 2:] / 2 >= -1e-6).all() and (xywh[:, :2] + xywh[:, 2:] / 2 <= 1 + 1e-6).all()
        counts += np.bincount(cls.astype(int), minlength=4)
    assert (counts > 0).all()
    assert FLIGHT_NAMES == UAD_NAMES == ["pole", "tree", "car", "person"]


def test_flight_merge_classes():
    _, lab = flight_scene(np.random.default_rng(1), 96, merge_classes=True, min_objects=8, max_objects=8)
    assert len(lab) and (lab[:, 0] == 0).all()


def _spy(monkeypatch):
    """Record what flight_scene rendered: the scene's obstacles, the camera view and the rig."""
    seen = {}
    real = world.render_view

    def spy(obstacles, rig, pose, camera, environment, *args, **kwargs):
        view = real(obstacles, rig, pose, camera, environment, *args, **kwargs)
        seen.update(obstacles=list(obstacles), view=view, rig=rig, pose=pose)
        return view

    monkeypatch.setattr(flight_module, "render_view", spy)
    return seen


def test_labels_are_the_visible_boxes_of_labelled_kinds(monkeypatch):
    """Each label is the tight box of one non-wall obstacle's pixels in the renderer's instance map;
    hidden and walled objects are left out; the class follows the kind."""
    seen = _spy(monkeypatch)
    checked = walls = 0
    for seed in range(12):
        _, lab = flight_scene(np.random.default_rng(seed), 128, wall_prob=1.0)
        view, obstacles, rig = seen["view"], seen["obstacles"], seen["rig"]
        assert rig.focal_px == pytest.approx(700.0 * 128 / 640) and (rig.width, rig.height) == (128, 96)
        expected = []
        for i, ob in enumerate(obstacles):
            ys, xs = np.nonzero(view.instance == i + 1)
            if ob.kind == "wall":
                walls += 1
                continue
            if len(xs) < 6 or len(xs) < flight_module.MIN_VISIBLE * view.full_pixels[i]:
                continue
            x1, y1, x2, y2 = xs.min(), ys.min(), xs.max() + 1, ys.max() + 1
            if x2 - x1 < 2 or y2 - y1 < 3:
                continue
            cls = UAD_NAMES.index(ob.kind)
            expected.append([cls, (x1 + x2) / 256, (y1 + y2) / 192, (x2 - x1) / 128, (y2 - y1) / 96])
        got = sorted(lab.tolist())
        np.testing.assert_allclose(np.array(sorted(expected)).reshape(-1, 5), np.array(got).reshape(-1, 5), atol=1e-6)
        checked += len(got)
    assert checked > 20 and walls > 5


def test_scene_geometry_follows_the_brief(monkeypatch):
    seen = _spy(monkeypatch)
    for seed in range(10):
        flight_scene(np.random.default_rng(seed), 96)
        pose, obstacles = seen["pose"], seen["obstacles"]
        assert 1.0 <= pose.altitude <= 3.0 and abs(pose.pitch) <= 0.1 and abs(pose.roll) <= 0.1
        fwd = np.array([np.sin(pose.yaw), np.cos(pose.yaw)])
        for ob in obstacles:
            ahead = np.array([ob.x - pose.x, ob.z - pose.z]) @ fwd
            if ob.kind != "wall":
                assert 1.0 - 1e-9 <= ahead <= 15.0 + 1e-9


def test_flight_writer_is_byte_identical_loadable_and_extends(tmp_path):
    y1 = make_flight_dataset(tmp_path / "a", n_train=3, n_val=2, imgsz=64, seed=4)
    y2 = make_flight_dataset(tmp_path / "b", n_train=3, n_val=2, imgsz=64, seed=4)
    assert _digest(y1.parent) == _digest(y2.parent)
    d = load_dataset_yaml(y1)
    assert d["names"] == ["pole", "tree", "car", "person"] and len(d["train"]) == 3 and len(d["val"]) == 2
    ds = YOLODataset(d["train"], imgsz=64, nc=d["nc"], verbose=False)
    assert set(ds.report.counts) <= {"empty_label"}
    make_flight_dataset(tmp_path / "c", n_train=4, n_val=0, imgsz=64, seed=4)
    same = "images/train/000002.jpg"
    assert (tmp_path / "c" / same).read_bytes() == (tmp_path / "a" / same).read_bytes()


def test_ensure_and_default_dataset_know_the_flight_kind(tmp_path, monkeypatch):
    spec = {"kind": "flight", "n_train": 2, "n_val": 1, "imgsz": [48, 64]}
    y = ensure_synth_dataset(tmp_path / "s", spec)
    stamp = y.stat().st_mtime_ns
    assert ensure_synth_dataset(tmp_path / "s", spec).stat().st_mtime_ns == stamp  # reused, not regenerated
    img = next((tmp_path / "s" / "images" / "train").iterdir())
    import cv2

    assert cv2.imread(str(img)).shape == (48, 64, 3)
    monkeypatch.setenv("UADLIB_DATA", str(tmp_path))
    y = default_dataset("flight", n_train=2, n_val=1, imgsz=64)
    assert y == tmp_path / "synth-flight" / "data.yaml" and y.is_file()


def test_cli_writes_a_flight_set(tmp_path, capsys):
    argv = ["flight", str(tmp_path / "f"), "--n-train", "2", "--n-val", "1", "--imgsz", "64", "--seed", "0"]
    assert synth_main([*argv, "--merge-classes"]) == 0
    assert str(tmp_path / "f" / "data.yaml") in capsys.readouterr().out
    assert load_dataset_yaml(tmp_path / "f" / "data.yaml")["names"] == ["obstacle"]


def test_cli_leaves_the_counts_to_each_kind(monkeypatch, tmp_path):
    import uadlib.data.synth as synth

    calls = {}
    for name in ("make_flight_dataset", "make_uad_dataset"):
        monkeypatch.setattr(synth, name, lambda out, _n=name, **kw: calls.setdefault(_n, kw) and tmp_path)
    synth_main(["flight", str(tmp_path / "x")])
    synth_main(["uad", str(tmp_path / "y"), "--n-val", "7"])
    assert "n_train" not in calls["make_flight_dataset"] and "n_val" not in calls["make_flight_dataset"]
    assert calls["make_uad_dataset"]["n_val"] == 7 and "n_train" not in calls["make_uad_dataset"]


def test_imgsz_validation():
    with pytest.raises(ValueError, match="32 px"):
        flight_scene(np.random.default_rng(0), 24)
    with pytest.raises(ValueError, match="imgsz"):
        flight_scene(np.random.default_rng(0), (10, 20, 30))  # type: ignore[arg-type]
