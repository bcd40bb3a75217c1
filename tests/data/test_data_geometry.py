"""Polygon geometry of the augmentation pipeline (visibility, clipped bounds) on hand-computed cases.

The box conversions it builds on are tested in tests/core/test_core_boxes.py.
"""

from __future__ import annotations

import numpy as np

from uadlib.data.geometry import clipped_bounds, visible_fraction


def test_visible_fraction_by_hand():
    square = np.array([[[0, 0], [10, 0], [10, 10], [0, 10]]], np.float32)
    assert visible_fraction(square, 10, 10)[0] == 1.0
    assert visible_fraction(square, 5, 10)[0] == 0.5
    assert visible_fraction(square + 20, 10, 10)[0] == 0.0


def test_clipped_bounds_by_hand():
    # a diamond centred at (10, 10) with radius 10, cut by the image 0..15 x 0..15
    diamond = np.array([[[10, 0], [20, 10], [10, 20], [0, 10]]], np.float64)
    xyxy, ok = clipped_bounds(diamond, (0, 0, 15, 15))
    assert ok[0]
    # the right corner (20, 10) is outside; the cut along x = 15 reaches y in [5, 15]; the bottom
    # corner (10, 20) is outside too and the cut along y = 15 reaches x in [5, 15]
    np.testing.assert_allclose(xyxy[0], [0, 0, 15, 15])
    xyxy, ok = clipped_bounds(diamond, (0, 0, 12, 6))
    # inside: edge (10,0)-(20,10) crosses x = 12 at y = 2 and the top corner; edge (0,10)-(10,0)
    # crosses y = 6 at x = 4; the rectangle corner (12, 6) is inside the diamond
    np.testing.assert_allclose(xyxy[0], [4, 0, 12, 6])
    _, ok = clipped_bounds(diamond + 100, (0, 0, 15, 15))
    assert not ok[0]
    # an image-sized rectangle inside a large box: the bounds are the image
    big = np.array([[[-5, -5], [50, -5], [50, 50], [-5, 50]]], np.float64)
    np.testing.assert_allclose(clipped_bounds(big, (0, 0, 20, 10))[0][0], [0, 0, 20, 10])
