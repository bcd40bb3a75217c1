"""The pursuit detector dataset: full frames and target crops of the pursuit world, one class ``drone``."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from uadlib.cli.synth import main as synth_main
from uadlib.data import load_dataset_yaml
from uadlib.data.synth import default_dataset, ensure_synth_dataset, make_pursuit_dataset, pursuit_scene
from uadlib.data.synth import pursuit as pursuit_module
from uadlib.data.synth.pursuit import PURSUIT_NAMES
from uadlib.worlds.pursuit.sequences import read_sequence

SRC = (320, 240)  # crops refer to this frame; only their windows are rendered


def _digest(folder):
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(folder)).encode() + p.read_bytes())
    return h.hexdigest()


def _spy(monkeypatch):
    """Record the worlds each scene built (the frame-size one and the one the crop geometry refers to)."""
    worlds = []
    real = pursuit_module.PursuitWorld

    def spy(*args, **kwargs):
        world = real(*args, **kwargs)
        worlds.append(world)
        return world

    monkeypatch.setattr(pursuit_module, "PursuitWorld", spy)
    return worlds


def test_scene_is_deterministic_and_labels_are_valid():
    a = pursuit_scene(np.random.default_rng(1), 64, source_size=SRC)
    b = pursuit_scene(np.random.default_rng(1), 64, source_size=SRC)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    labelled = 0
    for seed in range(8):
        img, lab = pursuit_scene(np.random.default_rng(seed), 64, source_size=SRC)
        assert img.shape == (48, 64, 3) and img.dtype == np.uint8
        assert lab.dtype == np.float32 and lab.shape[1] == 5 and len(lab) <= 1
        if len(lab):
            labelled += 1
            assert (lab[:, 0] == 0).all() and (lab[:, 3:] > 0).all()
            xy, wh = lab[:, 1:3], lab[:, 3:]
            assert (xy - wh / 2 >= -1e-6).all() and (xy + wh / 2 <= 1 + 1e-6).all()
    assert labelled >= 5
    assert PURSUIT_NAMES == ["drone"]


def test_full_frames_are_the_world_at_the_dataset_size(monkeypatch):
    worlds = _spy(monkeypatch)
    checked = 0
    for seed in range(10):
        img, lab = pursuit_scene(np.random.default_rng(seed), 96, crop_fraction=0.0, source_size=SRC)
        world = worlds[-1]
        assert (world.rig.width, world.rig.height) == (96, 72) and world.rig.focal_px == pytest.approx(
            worlds[-2].rig.focal_px * 96 / 320
        )  # the same field of view as the source frame
        assert np.array_equal(img, world.render())
        box = world.target_box()
        if box is None or min(box[2] - box[0], box[3] - box[1]) < 1:  # absent, or under a pixel
            assert len(lab) == 0
            continue
        b = np.asarray(box, np.float64)
        expected = [(b[0] + b[2]) / 192, (b[1] + b[3]) / 144, (b[2] - b[0]) / 96, (b[3] - b[1]) / 72]
        np.testing.assert_allclose(lab[0, 1:], expected, atol=1e-6)
        checked += 1
    assert checked >= 3


def test_crops_hold_the_target_and_enlarge_it(monkeypatch):
    worlds = _spy(monkeypatch)
    grown = 0
    for seed in range(6):
        img, lab = pursuit_scene(np.random.default_rng(seed), 64, crop_fraction=1.0, source_size=SRC)
        box = worlds[-1].target_box()  # the source frame's box
        if box is None:
            continue
        width_in_frame = (box[2] - box[0]) / SRC[0]
        assert len(lab) == 1
        assert lab[0, 3] >= 0.9 * width_in_frame  # a crop never shrinks the target relative to the image
        grown += lab[0, 3] > 1.4 * width_in_frame
    assert grown >= 2


def test_writer_is_byte_identical_loadable_and_registered(tmp_path, monkeypatch):
    kw = dict(n_train=2, n_val=1, imgsz=64, seed=3, source_size=SRC)
    y1 = make_pursuit_dataset(tmp_path / "a", **kw)
    y2 = make_pursuit_dataset(tmp_path / "b", **kw)
    assert _digest(y1.parent) == _digest(y2.parent)
    d = load_dataset_yaml(y1)
    assert d["names"] == ["drone"] and len(d["train"]) == 2 and len(d["val"]) == 1
    for label in (tmp_path / "a" / "labels" / "train").iterdir():
        for line in label.read_text().splitlines():
            fields = line.split()
            assert fields[0] == "0" and len(fields) == 5
    spec = {"kind": "pursuit", **kw}
    y = ensure_synth_dataset(tmp_path / "s", spec)
    stamp = y.stat().st_mtime_ns
    assert ensure_synth_dataset(tmp_path / "s", spec).stat().st_mtime_ns == stamp  # reused
    monkeypatch.setenv("UADLIB_DATA", str(tmp_path))
    y = default_dataset("pursuit", **kw)
    assert y == tmp_path / "synth-pursuit" / "data.yaml" and y.is_file()


def test_cli_writes_a_set_and_sequences(tmp_path, capsys, monkeypatch):
    calls = {}
    import uadlib.data.synth as synth

    monkeypatch.setattr(synth, "make_pursuit_dataset", lambda out, **kw: calls.setdefault("set", kw) and tmp_path)
    assert synth_main(["pursuit", str(tmp_path / "p"), "--n-train", "3", "--crop-fraction", "0.25"]) == 0
    assert calls["set"]["n_train"] == 3 and calls["set"]["crop_fraction"] == 0.25 and calls["set"]["imgsz"] == 320
    argv = ["pursuit-sequences", str(tmp_path / "q"), "--n-sequences", "1", "--n-frames", "2", "--imgsz", "64"]
    assert synth_main(argv) == 0
    assert "1 pursuit sequences" in capsys.readouterr().out
    seq = read_sequence(tmp_path / "q" / "pursuit_000")
    assert seq.frames.shape == (2, 48, 64, 3)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["pursuit", "x", "--crop-fraction", "2"], "crop-fraction"),
        (["pursuit-sequences", "x", "--n-frames", "0"], "n-frames"),
        (["pursuit", "x", "--merge-classes"], "merge-classes"),
        (["pursuit", "x", "--n-train", "-1"], "n-train"),
    ],
)
def test_cli_bad_flags_are_one_line_errors(argv, message, capsys):
    with pytest.raises(SystemExit) as err:
        synth_main(argv)
    assert err.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]


def test_cli_refuses_a_folder_that_is_not_a_sequence(tmp_path, capsys):
    (tmp_path / "q" / "pursuit_000").mkdir(parents=True)
    (tmp_path / "q" / "pursuit_000" / "notes.txt").write_text("mine")
    with pytest.raises(SystemExit) as err:
        synth_main(["pursuit-sequences", str(tmp_path / "q"), "--n-sequences", "1", "--n-frames", "1", "--imgsz", "32"])
    assert err.value.code == 2 and "not a pursuit sequence" in capsys.readouterr().err
    assert (tmp_path / "q" / "pursuit_000" / "notes.txt").read_text() == "mine"
