"""Collision geometry (separating-axis gap between rectangles) and the comparison statistics."""

import numpy as np

from uadlib.sim.road.metrics import comparison_stats, rectangle_corners, separation


def test_separating_axis_gap():
    a = rectangle_corners(np.array([0.0, 0.0]), 0.0, 4.0, 2.0)
    assert np.isclose(separation(a, rectangle_corners(np.array([7.0, 0.0]), 0.0, 4.0, 2.0)), 3.0)
    assert separation(a, rectangle_corners(np.array([3.0, 1.0]), 0.0, 4.0, 2.0)) < 0
    # A 2x2 square turned by 45° points a corner at a's side: the gap is exact, 4.2 - √2 - 2.
    b = rectangle_corners(np.array([4.2, 0.0]), np.pi / 4, 2.0, 2.0)
    assert separation(a, b) > 0 and np.isclose(separation(a, b), 4.2 - np.sqrt(2) - 2.0)
    # Batched over time.
    centres = np.column_stack([np.linspace(0, 10, 11), np.zeros(11)])
    gaps = separation(rectangle_corners(centres, np.zeros(11), 4.0, 2.0), np.broadcast_to(a, (11, 4, 2)))
    assert np.allclose(gaps[5:], np.arange(1, 7)) and np.all(gaps[:5] <= 0)


def test_comparison_stats():
    st = comparison_stats({"a": np.array([1.0, -3.0, 2.0])})
    assert st["a"] == {"peak": 3.0, "std": float(np.std([1.0, -3.0, 2.0])), "mean": 0.0}
