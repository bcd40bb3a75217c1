"""Polyline reference paths: projection, interpolation, look-ahead intersection, closed loops, validation."""

import numpy as np
import pytest

from uadlib.road.path import ReferencePath


def test_path_projection_and_interpolation():
    path = ReferencePath(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]))
    s, lat, seg = path.project(np.array([4.0, 1.5]))
    assert np.isclose(s, 4.0) and np.isclose(lat, 1.5) and seg == 0
    s, lat, _ = path.project(np.array([11.0, 5.0]))
    assert np.isclose(s, 15.0) and np.isclose(lat, -1.0)
    assert np.allclose(path.point_at(12.5), [10.0, 2.5])
    assert np.isclose(path.heading_at(12.5), np.pi / 2)
    assert np.allclose(path.point_at(99.0), [10.0, 10.0])
    goal = path.lookahead_point(np.array([5.0, 0.0]), 7.0, 5.0)
    assert np.isclose(np.linalg.norm(goal - [5.0, 0.0]), 7.0) and goal[0] == 10.0


def test_closed_path_wraps():
    c = ReferencePath.circle((0.0, 0.0), 10.0, n=100)
    assert c.closed and np.isclose(c.length, 2 * 100 * 10 * np.sin(np.pi / 100))
    assert np.allclose(c.point_at(c.length + 1e-9), c.point_at(0.0))


def test_path_validation():
    with pytest.raises(ValueError, match="M >= 2"):
        ReferencePath(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="zero-length"):
        ReferencePath(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]))
