"""uad-avoid's stereo input: image pairs, folders paired by name or order, videos in step, clear errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from uadlib.avoid.sources import count_pairs, stereo_pairs
from uadlib.runtime.errors import RuntimeInputError


def _write(path, value, size=(24, 16)):
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.full((size[1], size[0], 3), value, np.uint8))
    return path


def test_an_image_pair_gives_one_frame(tmp_path):
    a, b = _write(tmp_path / "l.png", 10), _write(tmp_path / "r.png", 20)
    pairs = list(stereo_pairs(a, b))
    assert len(pairs) == 1 and count_pairs(a, b) == 1
    assert pairs[0].name == "l" and pairs[0].left[0, 0, 0] == 10 and pairs[0].right[0, 0, 0] == 20


def test_folders_pair_by_name_when_the_names_match(tmp_path):
    for name, v in (("b.png", 2), ("a.png", 1)):
        _write(tmp_path / "L" / name, v)
        _write(tmp_path / "R" / name, v + 100)
    pairs = list(stereo_pairs(tmp_path / "L", tmp_path / "R"))
    assert [p.name for p in pairs] == ["a", "b"]
    assert [(int(p.left[0, 0, 0]), int(p.right[0, 0, 0])) for p in pairs] == [(1, 101), (2, 102)]


def test_folders_with_other_names_pair_by_order_and_need_equal_counts(tmp_path):
    for i in range(3):
        _write(tmp_path / "L" / f"left_{i}.png", i)
        _write(tmp_path / "R" / f"right_{i}.png", 50 + i)
    pairs = list(stereo_pairs(tmp_path / "L", tmp_path / "R"))
    assert [(int(p.left[0, 0, 0]), int(p.right[0, 0, 0])) for p in pairs] == [(0, 50), (1, 51), (2, 52)]
    (tmp_path / "R" / "right_2.png").unlink()
    with pytest.raises(RuntimeInputError, match="cannot pair"):
        stereo_pairs(tmp_path / "L", tmp_path / "R")


def test_unreadable_or_mismatched_pairs_are_reported_not_raised(tmp_path):
    _write(tmp_path / "L" / "a.png", 1)
    (tmp_path / "R").mkdir()
    (tmp_path / "R" / "a.png").write_bytes(b"not an image")
    _write(tmp_path / "L" / "b.png", 1)
    _write(tmp_path / "R" / "b.png", 1, size=(30, 16))
    pairs = list(stereo_pairs(tmp_path / "L", tmp_path / "R"))
    assert pairs[0].left is None and "cannot be read" in pairs[0].problem
    assert pairs[1].left is None and "24x16" in pairs[1].problem and "30x16" in pairs[1].problem


@pytest.mark.parametrize("case", ["missing", "mixed", "empty"])
def test_bad_inputs_raise_one_line_errors(tmp_path, case):
    img = _write(tmp_path / "a.png", 1)
    (tmp_path / "empty").mkdir()
    other = {"missing": tmp_path / "nope.png", "mixed": tmp_path / "empty", "empty": tmp_path / "empty"}[case]
    first = tmp_path / "empty" if case == "empty" else img
    with pytest.raises(RuntimeInputError) as err:
        list(stereo_pairs(first, other))
    assert "\n" not in str(err.value)


def test_two_videos_are_read_in_step(tmp_path):
    paths = []
    for side, base in (("l", 0), ("r", 100)):
        path = tmp_path / f"{side}.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 5.0, (32, 24))
        assert writer.isOpened()
        for i in range(3):
            writer.write(np.full((24, 32, 3), base + 40 * i, np.uint8))
        writer.release()
        paths.append(path)
    pairs = list(stereo_pairs(*paths))
    assert len(pairs) == 3 and count_pairs(*paths) == 3
    assert [p.name for p in pairs] == ["l_000000", "l_000001", "l_000002"]
    assert abs(int(pairs[2].left[5, 5, 1]) - 80) <= 6 and abs(int(pairs[2].right[5, 5, 1]) - 180) <= 6
    assert pairs[0].fps == pytest.approx(5.0)
