"""Frame conventions: known rotations, Eq. 2, inverses."""

import math

import numpy as np
import pytest

from uadlib.mapping import Pose, body_to_world, yaw_body_to_world
from uadlib.mapping.pose import rotation_body_to_world, world_to_body

FWD, RIGHT, UP = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])


def test_yaw_matrix_is_eq2():
    psi = math.radians(30.0)
    c, s = math.cos(psi), math.sin(psi)
    np.testing.assert_allclose(yaw_body_to_world(psi), [[c, s, 0], [-s, c, 0], [0, 0, 1]])


@pytest.mark.parametrize(
    "yaw_deg, forward_enu",
    [(0, (0, 1, 0)), (90, (1, 0, 0)), (180, (0, -1, 0)), (-90, (-1, 0, 0))],
)
def test_heading_is_clockwise_from_north(yaw_deg, forward_enu):
    rot = rotation_body_to_world(0.0, 0.0, math.radians(yaw_deg))
    np.testing.assert_allclose(rot @ FWD, forward_enu, atol=1e-12)
    np.testing.assert_allclose(Pose.from_degrees(np.zeros(3), yaw_deg=yaw_deg).heading(), forward_enu, atol=1e-12)


def test_pitch_and_roll_signs():
    nose_up = rotation_body_to_world(0.0, math.radians(90), 0.0)
    np.testing.assert_allclose(nose_up @ FWD, UP, atol=1e-12)
    right_down = rotation_body_to_world(math.radians(90), 0.0, 0.0)
    np.testing.assert_allclose(right_down @ RIGHT, -UP, atol=1e-12)


def test_yaw_then_pitch():
    # Facing east, nose up 30 deg: the forward axis points east and up.
    rot = rotation_body_to_world(0.0, math.radians(30), math.radians(90))
    np.testing.assert_allclose(rot @ FWD, [math.cos(math.radians(30)), 0, 0.5], atol=1e-12)
    np.testing.assert_allclose(rot @ RIGHT, [0, -1, 0], atol=1e-12)  # right wing points south


def test_rotation_is_orthonormal_and_inverse_roundtrips():
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = Pose(rng.normal(size=3) * 50, *rng.uniform(-math.pi, math.pi, 3))
        rot = pose.rotation()
        np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        pts = rng.normal(size=(10, 3))
        np.testing.assert_allclose(world_to_body(body_to_world(pts, pose), pose), pts, atol=1e-9)
        np.testing.assert_allclose(
            world_to_body(body_to_world(pts, pose, level=True), pose, level=True), pts, atol=1e-9
        )


def test_level_transform_ignores_roll_and_pitch():
    pose = Pose.from_degrees([1.0, 2.0, 3.0], roll_deg=10, pitch_deg=-5, yaw_deg=90)
    np.testing.assert_allclose(body_to_world(np.array([[0.0, 4.0, 0.0]]), pose, level=True), [[5.0, 2.0, 3.0]])


def test_bad_pose():
    with pytest.raises(ValueError, match="position"):
        Pose(np.zeros(2))
    with pytest.raises(ValueError, match="yaw"):
        Pose(np.zeros(3), yaw=float("nan"))
