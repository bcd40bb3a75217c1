"""Result objects, label lines, drawing and the run-directory rule."""

from __future__ import annotations

import numpy as np
import pytest

from uadlib.runtime import ImageResult, Timing
from uadlib.runtime.draw import draw_result
from uadlib.runtime.preprocess import LetterboxMap
from uadlib.runtime.results import TimingStats, build_result
from uadlib.runtime.writers import label_lines, prediction_record

NAMES = ["pole", "tree"]


def test_label_lines_detect_are_normalised_centre_size():
    res = ImageResult(np.array([[10, 20, 50, 60, 0.9, 1]], np.float32), "detect", NAMES, (100, 200))
    assert label_lines(res) == ["1 0.150000 0.400000 0.200000 0.400000"]
    assert label_lines(res, save_conf=True) == ["1 0.150000 0.400000 0.200000 0.400000 0.90000"]


def test_label_lines_obb_are_normalised_corners():
    res = ImageResult(np.array([[100, 50, 40, 20, 0.0, 0.8, 0]], np.float32), "obb", NAMES, (100, 200))
    vals = [float(v) for v in label_lines(res)[0].split()[1:]]
    np.testing.assert_allclose(vals, [0.6, 0.6, 0.4, 0.6, 0.4, 0.4, 0.6, 0.4], atol=1e-6)


def test_build_result_undoes_the_letterbox_and_drops_non_finite_rows():
    lb = LetterboxMap((100, 200), (0.5, 0.5), (0.0, 25.0))  # 200x100 image into 100x100, padded 25 on top
    det = np.array([[10, 35, 30, 45, 0.9, 0], [0, 0, np.nan, 5, 0.8, 1], [-10, 20, 120, 90, 0.7, 1]], np.float32)
    res = build_result(det, lb, "detect", NAMES)
    np.testing.assert_allclose(res.xyxy, [[20, 20, 60, 40], [0, 0, 200, 100]])
    assert [d.name for d in res] == ["pole", "tree"] and res.cls.tolist() == [0, 1]


def test_empty_results_have_empty_views():
    for task, width in (("detect", 6), ("obb", 7)):
        res = ImageResult(np.zeros((0, width), np.float32), task, NAMES, (10, 10))
        assert len(res) == 0 and res.xyxy.shape == (0, 4) and res.polygons.shape == (0, 4, 2)
        assert res.xywhr.shape == (0, 5) and label_lines(res) == [] and "no detections" in repr(res)


def test_result_arrays_are_read_only():
    res = ImageResult(np.array([[1, 2, 3, 4, 0.5, 0]], np.float32), "detect", NAMES, (10, 10))
    for arr in (res.data, res.xyxy, res.conf, res.cls, res.polygons, res.xywhr):
        with pytest.raises(ValueError):
            arr[...] = 0


def test_prediction_record_and_draw(tmp_path):
    res = ImageResult(np.array([[5, 5, 40, 30, 0.9, 1]], np.float32), "detect", NAMES, (50, 60))
    rec = prediction_record(tmp_path / "x.jpg", None, res)
    assert rec["detections"] == [{"cls": 1, "name": "tree", "conf": 0.9, "xyxy": [5.0, 5.0, 40.0, 30.0]}]
    img = np.zeros((50, 60, 3), np.uint8)
    drawn = draw_result(img, res)
    assert drawn.shape == img.shape and drawn.any() and not img.any()  # a copy was drawn on


def test_timing_stats():
    stats = TimingStats()
    share = stats.add(4, 8.0, 40.0, 4.0)
    assert share == Timing(2.0, 10.0, 1.0) and share.total == 13.0
    stats.add(1, 1.0, 10.0, 1.0)
    assert stats.mean() == Timing(9.0 / 5, 50.0 / 5, 5.0 / 5) and "ms inference" in str(stats.mean())
