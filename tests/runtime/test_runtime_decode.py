"""Output layouts: uadlib's canonical one passes through; foreign ones are recognised and rewritten."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uadlib.ops.nms import _candidates
from uadlib.runtime import RuntimeInputError, infer_layout, to_canonical
from uadlib.runtime.decode import candidate_boxes, candidates


def test_canonical_layout_passes_through():
    raw = np.random.default_rng(0).random((2, 7, 50), dtype=np.float32)
    lay = infer_layout(raw.shape, "detect", 3)
    assert lay.anchors_last and not lay.objectness
    assert to_canonical(raw, lay) is raw
    assert infer_layout((1, 8, 50), "obb", 3).channels == 8


def test_anchors_first_layout_is_transposed():
    raw = np.random.default_rng(1).random((2, 50, 7), dtype=np.float32)
    lay = infer_layout(raw.shape, "detect", 3)
    assert not lay.anchors_last
    np.testing.assert_array_equal(to_canonical(raw, lay), raw.transpose(0, 2, 1))


def test_v5_objectness_rows_multiply_the_class_scores():
    """The original YOLOv5 export: (B, A, 5 + nc) with objectness after the box."""
    raw = np.random.default_rng(2).random((1, 40, 8), dtype=np.float32)  # nc = 3
    lay = infer_layout(raw.shape, "detect", 3)
    assert lay.objectness and not lay.anchors_last
    out = to_canonical(raw, lay)
    assert out.shape == (1, 7, 40)
    np.testing.assert_array_equal(out[0, :4], raw[0, :, :4].T)
    np.testing.assert_allclose(out[0, 4:], (raw[0, :, 5:] * raw[0, :, 4:5]).T)


def test_float16_outputs_become_float32():
    raw = np.ones((1, 6, 10), np.float16)
    assert to_canonical(raw, infer_layout(raw.shape, "detect", 2)).dtype == np.float32


@pytest.mark.parametrize("shape,task,nc", [((1, 9, 50), "detect", 3), ((1, 7, 50), "obb", 4), ((7, 50), "detect", 3)])
def test_shapes_that_fit_no_layout_are_named(shape, task, nc):
    with pytest.raises(RuntimeInputError, match="shape|dims"):
        infer_layout(shape, task, nc)


def test_unknown_task():
    with pytest.raises(RuntimeInputError, match="task must be one of"):
        infer_layout((1, 7, 50), "segment", 3)


@pytest.mark.parametrize("multi_label", [False, True])
@pytest.mark.parametrize("classes", [None, [0, 2]])
def test_candidates_match_torch(multi_label, classes):
    rng = np.random.default_rng(3)
    x = rng.random((300, 4 + 5), dtype=np.float32)
    x[::9, 4:] = 0.5  # ties between classes: the first one wins
    x[::13, 6] = np.nan
    rows, conf, cls = candidates(x, 5, 0.3, multi_label, classes)
    t_rows, t_conf, t_cls = _candidates(torch.from_numpy(x), 5, 0.3, multi_label, classes)
    np.testing.assert_array_equal(rows, t_rows.numpy())
    np.testing.assert_array_equal(conf, t_conf.numpy())
    np.testing.assert_array_equal(cls, t_cls.numpy())


def test_candidate_boxes_per_task():
    rows = np.array([[10, 20, 4, 6, 0.9, 0.3]], np.float32)
    np.testing.assert_allclose(candidate_boxes(rows, "detect", 2), [[8, 17, 12, 23]])
    np.testing.assert_allclose(candidate_boxes(rows, "obb", 1), [[10, 20, 4, 6, 0.3]])
