"""Pursuit sequences: shapes, determinism, the range sweep, and the single-object-tracking layout's round trip."""

from __future__ import annotations

import numpy as np
import pytest

from uadlib.worlds.pursuit import (
    PursuitSequence,
    PursuitWorld,
    load_sequences,
    make_pursuit_sequence,
    read_sequence,
    write_sequences,
)
from uadlib.worlds.pursuit.motion import FAR_M, NEAR_M
from uadlib.worlds.pursuit.sequences import sequence_folders, sequence_seed, write_sequence

SIZE = (96, 72)


def test_sequence_shapes_determinism_and_prefix():
    a = make_pursuit_sequence(3, 4, SIZE)
    assert a.frames.shape == (4, 72, 96, 3) and a.frames.dtype == np.uint8
    assert a.boxes.shape == (4, 4) and a.boxes.dtype == np.float32
    assert a.distances.shape == (4,) and a.distances.dtype == np.float32 and len(a) == 4
    b = make_pursuit_sequence(3, 2, SIZE)
    assert np.array_equal(a.frames[:2], b.frames) and np.array_equal(a.boxes[:2], b.boxes, equal_nan=True)
    c = make_pursuit_sequence(4, 2, SIZE)
    assert not np.array_equal(a.frames[:2], c.frames)


def test_sequence_ground_truth_is_the_worlds():
    seq = make_pursuit_sequence(5, 3, SIZE)
    world = PursuitWorld(5, SIZE, follower="scripted")
    for k in range(3):
        world.seek(k)
        box = world.target_box()
        expected = np.full(4, np.nan, np.float32) if box is None else box
        np.testing.assert_array_equal(seq.boxes[k], expected)
        assert seq.distances[k] == pytest.approx(world.target_distance(), rel=1e-6)


def _distances(seed: int, n_frames: int = 150, fps: float = 30.0) -> np.ndarray:
    """The range of the target from the scripted camera, frame by frame (no rendering needed)."""
    world = PursuitWorld(seed, SIZE, follower="scripted")
    out = []
    for k in range(n_frames):
        world.seek(k)
        out.append(world.target_distance())
    return np.array(out)


@pytest.mark.parametrize("seed", range(8))
def test_every_sequence_sweeps_near_and_far(seed):
    d = _distances(seed)
    assert d.min() <= 3.5 and d.max() >= 8.0  # both ranges of the paper's split (<= 5 m, > 5 m), with margin
    assert NEAR_M - 0.2 <= d.min() and d.max() <= FAR_M + 0.5
    assert np.abs(np.diff(d)).max() < 0.5  # smooth: under 15 m/s radial speed at 30 fps


def test_target_is_in_view_most_of_the_time_and_sometimes_leaves_it():
    seen = []
    for seed in range(4):
        world = PursuitWorld(seed, SIZE, follower="scripted")
        for k in range(0, 150, 10):
            world.seek(k)
            seen.append(world.target_box() is not None)
    seen_by_seed = np.array(seen).reshape(4, -1).mean(1)
    assert seen_by_seed.mean() > 0.8
    assert seen_by_seed.min() < 1.0  # some sequence (a wide-swinging one) loses the target for a while


def test_written_layout_round_trips(tmp_path):
    out = write_sequences(tmp_path / "seqs", n_sequences=2, seed=1, n_frames=3, image_size=SIZE)
    assert out == tmp_path / "seqs"
    folders = sequence_folders(out)
    assert [p.name for p in folders] == ["pursuit_000", "pursuit_001"]
    assert sorted(p.name for p in (folders[0] / "img").iterdir()) == ["00001.jpg", "00002.jpg", "00003.jpg"]
    back = load_sequences(out)
    for i, seq in enumerate(back):
        original = make_pursuit_sequence(sequence_seed(1, i), 3, SIZE)
        assert seq.name == f"pursuit_{i:03d}"
        np.testing.assert_allclose(seq.boxes, original.boxes, atol=1e-3)
        np.testing.assert_allclose(seq.distances, original.distances, atol=1e-4)
        assert np.abs(seq.frames.astype(int) - original.frames).mean() < 4  # JPEG
    line = (folders[0] / "groundtruth_rect.txt").read_text().splitlines()[0]
    x, y, w, h = (float(v) for v in line.split(","))
    np.testing.assert_allclose([x, y, x + w, y + h], back[0].boxes[0], atol=1e-3)


def test_absent_targets_are_nan_rows(tmp_path):
    frames = np.random.default_rng(0).integers(0, 255, (3, 24, 32, 3), dtype=np.uint8)
    boxes = np.array([[1, 2, 5, 7], [np.nan] * 4, [3.5, 4.25, 10, 12]], np.float32)
    seq = PursuitSequence(frames, boxes, np.array([1.5, 2.0, 2.5], np.float32), "hand")
    folder = write_sequence(seq, tmp_path / "hand")
    assert (folder / "groundtruth_rect.txt").read_text().splitlines()[1] == "NaN,NaN,NaN,NaN"
    back = read_sequence(folder)
    np.testing.assert_array_equal(back.boxes, boxes)
    np.testing.assert_array_equal(back.distances, seq.distances)
    assert back.name == "hand"


def test_reading_reports_a_bad_layout(tmp_path):
    frames = np.zeros((2, 16, 16, 3), np.uint8)
    seq = PursuitSequence(frames, np.zeros((2, 4), np.float32), np.ones(2, np.float32), "s")
    folder = write_sequence(seq, tmp_path / "s")
    (folder / "groundtruth_rect.txt").write_text("1,2,3,4\n")
    with pytest.raises(ValueError, match="2 images in img/ but 1 rows"):
        read_sequence(folder)
    (folder / "groundtruth_rect.txt").write_text("1,2,3\n1,2,3,4\n")
    with pytest.raises(ValueError, match="groundtruth_rect.txt:1: expected 4 numbers"):
        read_sequence(folder)
    with pytest.raises(FileNotFoundError, match="groundtruth_rect"):
        read_sequence(tmp_path)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "x.txt").write_text("not a sequence")
    with pytest.raises(FileExistsError, match="not a pursuit sequence"):
        write_sequence(seq, tmp_path / "other")


def test_bad_arguments():
    with pytest.raises(ValueError, match="follower"):
        make_pursuit_sequence(0, 2, SIZE, follower="commanded")
    with pytest.raises(ValueError, match="n_frames"):
        make_pursuit_sequence(0, 0, SIZE)
    with pytest.raises(ValueError, match="n_sequences"):
        write_sequences("unused", 0)
