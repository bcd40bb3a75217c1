"""Box conversions of uadlib.core.boxes against OpenCV, the torch twin in uadlib.ops.obb and hand-computed cases."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from uadlib.core.boxes import (
    canonical_xywhr,
    corners2xywhr,
    corners2xyxy,
    polygon_area,
    xywh2xyxy,
    xywhr2corners,
    xyxy2corners,
    xyxy2xywh,
)
from uadlib.ops.obb import xywhr2corners as xywhr2corners_torch

XYWH = [[10.0, 20.0, 4.0, 6.0], [0.0, 0.0, 2.0, 2.0]]
XYXY = [[8.0, 17.0, 12.0, 23.0], [-1.0, -1.0, 1.0, 1.0]]


def _same_polygon(a, b, atol=1e-3):
    """Two (4, 2) rectangles cover the same set of corners (in any order)."""
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
    return d.min(1).max() < atol


# -- axis-aligned conversions: numpy arrays, lists, torch tensors -----------------------------------


def test_xywh_xyxy_on_numpy_by_hand_and_round_trip():
    out = xywh2xyxy(np.array(XYWH))
    assert isinstance(out, np.ndarray) and out.dtype == np.float64
    np.testing.assert_allclose(out, XYXY)
    np.testing.assert_allclose(xyxy2xywh(out), XYWH)
    boxes = np.random.default_rng(0).uniform(1, 50, (3, 5, 4)).astype(np.float32)  # any leading shape
    back = xyxy2xywh(xywh2xyxy(boxes))
    assert back.shape == boxes.shape and back.dtype == np.float32
    np.testing.assert_allclose(back, boxes, rtol=1e-5)


def test_conversions_leave_their_input_alone_and_float_integer_boxes():
    x = np.array([[10, 20, 4, 6]])
    out = xywh2xyxy(x)
    assert out.dtype.kind == "f" and x.tolist() == [[10, 20, 4, 6]]
    np.testing.assert_allclose(out, [[8, 17, 12, 23]])
    np.testing.assert_allclose(xyxy2xywh(np.array([[1, 1, 4, 2]])), [[2.5, 1.5, 3, 1]])  # halves survive


def test_xywh_xyxy_accept_lists():
    out = xywh2xyxy(XYWH)
    assert isinstance(out, np.ndarray)
    np.testing.assert_allclose(out, XYXY)
    np.testing.assert_allclose(xyxy2xywh(XYXY), XYWH)
    np.testing.assert_allclose(xywh2xyxy([10, 20, 4, 6]), XYXY[0])  # one box


def test_xywh_xyxy_on_tensors_keep_type_dtype_and_device():
    x = torch.tensor(XYWH, dtype=torch.float64)
    out = xywh2xyxy(x)
    assert isinstance(out, torch.Tensor) and out.dtype == torch.float64 and out.device == x.device
    torch.testing.assert_close(out, torch.tensor(XYXY, dtype=torch.float64))
    torch.testing.assert_close(xyxy2xywh(out), x)
    torch.testing.assert_close(x, torch.tensor(XYWH, dtype=torch.float64))  # input untouched


@pytest.mark.parametrize("fn", [xywh2xyxy, xyxy2xywh])
def test_gradients_flow_through_the_tensor_conversions(fn):
    x = torch.tensor(XYWH if fn is xywh2xyxy else XYXY, requires_grad=True)
    weights = torch.arange(1.0, 9.0).view(2, 4)
    (fn(x) * weights).sum().backward()
    # both are linear maps: the gradient is the transpose of their matrix applied to the weights
    if fn is xywh2xyxy:  # x1 = cx - w/2, y1 = cy - h/2, x2 = cx + w/2, y2 = cy + h/2
        m = torch.tensor([[1, 0, 1, 0], [0, 1, 0, 1], [-0.5, 0, 0.5, 0], [0, -0.5, 0, 0.5]])
    else:  # cx = (x1 + x2)/2, cy = (y1 + y2)/2, w = x2 - x1, h = y2 - y1
        m = torch.tensor([[0.5, 0, -1, 0], [0, 0.5, 0, -1], [0.5, 0, 1, 0], [0, 0.5, 0, 1]])
    torch.testing.assert_close(x.grad, weights @ m.T)


def test_xyxy_corners_and_back():
    xyxy = np.array([[1, 2, 5, 8], [0, 0, 3, 3]], np.float64)
    corners = xyxy2corners(xyxy)
    assert corners.shape == (2, 4, 2) and corners.dtype == np.float32
    np.testing.assert_allclose(corners[0], [[1, 2], [5, 2], [5, 8], [1, 8]])  # tl, tr, br, bl
    np.testing.assert_allclose(corners2xyxy(corners), xyxy)
    rotated = xywhr2corners(np.array([[10, 10, 4, 2, np.pi / 4]]))
    half = (4 + 2) / 2 / np.sqrt(2)  # the hull of a square-ish box turned by 45 degrees
    np.testing.assert_allclose(corners2xyxy(rotated)[0], [10 - half, 10 - half, 10 + half, 10 + half], atol=1e-5)


# -- oriented boxes ------------------------------------------------------------------------------


def test_corners_match_the_torch_twin():
    boxes = np.array([[10, 20, 8, 4, 0.3], [0, 0, 2, 6, -1.0], [5, 5, 3, 3, 2.0]], np.float64)
    ours = xywhr2corners(boxes)
    ref = xywhr2corners_torch(torch.tensor(boxes)).numpy()
    np.testing.assert_allclose(ours, ref, atol=1e-5)


def test_corners_match_the_torch_twin_on_random_boxes():
    rng = np.random.default_rng(3)
    boxes = np.concatenate(
        (rng.uniform(-50, 50, (300, 2)), rng.uniform(0.1, 40, (300, 2)), rng.uniform(-7, 7, (300, 1))), 1
    )
    np.testing.assert_allclose(xywhr2corners(boxes), xywhr2corners_torch(torch.tensor(boxes)).numpy(), atol=1e-4)
    # the order (+w+h, -w+h, -w-h, +w-h) by hand at angle 0: x right, y down
    np.testing.assert_allclose(xywhr2corners(np.array([[0, 0, 4, 2, 0.0]]))[0], [[2, 1], [-2, 1], [-2, -1], [2, -1]])


def test_canonical_angle_range_and_same_rectangle():
    rng = np.random.default_rng(0)
    boxes = np.concatenate(
        (rng.uniform(0, 100, (200, 2)), rng.uniform(1, 30, (200, 2)), rng.uniform(-10, 10, (200, 1))), 1
    )
    canon = canonical_xywhr(boxes)
    assert (canon[:, 4] >= 0).all() and (canon[:, 4] < np.pi / 2).all()
    for a, b in zip(xywhr2corners(boxes), xywhr2corners(canon)):
        assert _same_polygon(a, b)
    # hand case: angle 100 deg -> 10 deg with width and height swapped
    out = canonical_xywhr(np.array([[0, 0, 4, 2, np.radians(100)]]))[0]
    np.testing.assert_allclose(out, [0, 0, 2, 4, np.radians(10)], atol=1e-9)
    # exactly pi/2 is the same box at 0, swapped
    np.testing.assert_allclose(canonical_xywhr(np.array([[0, 0, 4, 2, np.pi / 2]]))[0], [0, 0, 2, 4, 0], atol=1e-9)


def test_corners2xywhr_recovers_rectangles():
    rng = np.random.default_rng(1)
    boxes = np.concatenate(
        (rng.uniform(20, 80, (100, 2)), rng.uniform(2, 40, (100, 2)), rng.uniform(0, np.pi / 2, (100, 1))), 1
    )
    corners = xywhr2corners(boxes)
    shuffled = np.roll(corners, 1, axis=1)[:, ::-1]  # other start corner and orientation
    for c in (corners, shuffled):
        fit = corners2xywhr(c)
        for a, b in zip(xywhr2corners(fit), corners):
            assert _same_polygon(a, b, atol=1e-2)
    assert corners2xywhr(np.zeros((0, 4, 2))).shape == (0, 5)


def test_corners2xywhr_min_area_matches_opencv_on_parallelograms():
    """Sheared rectangles: our fit has the area of OpenCV's minimum-area rectangle."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        base = xywhr2corners(np.array([[50, 50, rng.uniform(5, 40), rng.uniform(5, 40), rng.uniform(0, 3)]]))[0]
        shear = np.array([[1, rng.uniform(-0.5, 0.5)], [rng.uniform(-0.5, 0.5), 1]])
        quad = (base - 50) @ shear.T + 50
        (cx, cy), (w, h), _ = cv2.minAreaRect(quad.astype(np.float32))
        fit = corners2xywhr(quad[None])[0]
        np.testing.assert_allclose(fit[2] * fit[3], w * h, rtol=1e-3)
        np.testing.assert_allclose(fit[:2], [cx, cy], atol=1e-2)


def test_polygon_area_by_hand():
    square = np.array([[[0, 0], [10, 0], [10, 10], [0, 10]]], np.float32)
    assert polygon_area(square)[0] == 100
    assert polygon_area(square[:, ::-1])[0] == 100  # either orientation
    triangle = np.array([[[0, 0], [4, 0], [0, 3]]], np.float64)
    assert polygon_area(triangle)[0] == 6
    np.testing.assert_allclose(polygon_area(xywhr2corners(np.array([[5, 5, 4, 3, 0.7]]))), [12], rtol=1e-5)
