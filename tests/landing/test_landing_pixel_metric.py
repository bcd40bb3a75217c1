"""Pixel error -> metric error (paper 004 Eqs. 10-14) against hand values and a naive pinhole model."""

import numpy as np
import pytest

from uadlib.landing.pixel_metric import (
    DownwardCamera,
    attitude_matrix,
    compensate_range,
    corrected_height,
    paper_attitude_compensation,
    pixel_to_ground_offset,
    pixel_to_metric_level,
    pixel_to_sensor_mm,
    project_ground_point,
    sensor_to_metric,
)


def _rx(a):
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def _ry(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def _naive_pixels(offset, height, roll, pitch, cam):
    """Independent pinhole projection: camera x along body y, camera y along body x, axis along -z."""
    r_wb = _ry(pitch) @ _rx(roll)
    x_c, y_c, z_c = r_wb @ [0, 1, 0], r_wb @ [1, 0, 0], r_wb @ [0, 0, -1]
    d = np.array([offset[0], offset[1], -height])
    pitch_mm = np.array(cam.pixel_size_um) * 1e-3 * np.array(cam.sensor_resolution) / np.array(cam.image_resolution)
    return cam.focal_length_mm * np.array([d @ x_c, d @ y_c]) / (d @ z_c) / pitch_mm


def test_eq10_and_eq13_hand_values():
    cam = DownwardCamera()  # f 3.35 mm, 2.2 um, 2592x1944 -> 640x480
    # Eq. 10: 10 px in the 640-wide image = 10 * (2592/640) * 2.2e-3 mm on the sensor.
    assert np.allclose(pixel_to_sensor_mm([10.0, 0.0], cam), [10 * 4.05 * 2.2e-3, 0.0])
    # Eq. 13: P = R (h - f) / f, with h in mm.
    r = 0.0891
    assert np.isclose(sensor_to_metric([r, 0.0], 2.54, cam)[0], r * (2540 - 3.35) / 3.35 * 1e-3)
    pinhole = DownwardCamera(thin_lens=False)
    assert np.isclose(sensor_to_metric([r, 0.0], 2.54, pinhole)[0], r * 2540 / 3.35 * 1e-3)
    # Level conversion maps u (image width) to y and v (image height) to x, as in the paper.
    lvl = pixel_to_metric_level([10.0, -20.0], 2.54, cam)
    assert np.isclose(lvl[1], r * (2540 - 3.35) / 3.35 * 1e-3) and np.isclose(lvl[0], -2 * lvl[1])


def test_projection_matches_naive_pinhole():
    cam = DownwardCamera(thin_lens=False)
    for roll, pitch, off in [(0.0, 0.0, (0.3, -0.2)), (0.2, -0.1, (-0.8, 1.22)), (-0.25, 0.26, (1.0, 0.5))]:
        px, vis = project_ground_point(np.array(off), 2.54, roll, pitch, cam)
        assert np.allclose(px, _naive_pixels(off, 2.54, roll, pitch, cam), atol=1e-9)


def test_attitude_matrix_is_the_papers_thrust_split():
    roll, pitch = 0.3, -0.2
    rot = attitude_matrix(roll, pitch)
    assert np.allclose(rot @ rot.T, np.eye(3)) and np.isclose(np.linalg.det(rot), 1.0)
    assert np.allclose(rot, _ry(pitch) @ _rx(roll))
    # u_x, u_y, u_z of Section 3.1 with yaw 0.
    expected = [np.cos(roll) * np.sin(pitch), -np.sin(roll), np.cos(roll) * np.cos(pitch)]
    assert np.allclose(rot[:, 2], expected)


def test_round_trip_within_one_percent_for_tilts_up_to_15_degrees():
    """Project known ground points with a tilted pinhole camera (naive model), convert back with the
    paper's thin-lens conversion plus attitude compensation: error <= 1 % of the true offset."""
    cam = DownwardCamera()
    pinhole = DownwardCamera(thin_lens=False)
    tilts = np.radians([-15, -8, 0, 8, 15])
    worst, checked = 0.0, 0
    for h in (1.5, 2.54, 5.0):
        for roll in tilts:
            for pitch in tilts:
                for off in [(0.2, 0.0), (0.0, -0.4), (-0.8, 1.22), (0.6, 0.6), (1.5, -0.3)]:
                    px = _naive_pixels(off, h, roll, pitch, pinhole)
                    if np.any(np.abs(px) > np.array(cam.image_resolution) / 2):
                        continue  # outside the image: no detection to convert
                    back = pixel_to_ground_offset(px, h, roll, pitch, cam)
                    worst = max(worst, np.linalg.norm(back - off) / np.linalg.norm(off))
                    checked += 1
    assert checked > 250
    assert worst <= 0.01
    # The exact pinhole inverse is exact; the 1 % budget is only the thin-lens term f / h.
    px, _ = project_ground_point(np.array([0.6, -0.9]), 2.0, 0.2, -0.15, pinhole)
    assert np.allclose(pixel_to_ground_offset(px, 2.0, 0.2, -0.15, pinhole), [0.6, -0.9], atol=1e-12)


def test_vectorised_conversion_and_level_case():
    cam = DownwardCamera()
    offs = np.array([[0.1, 0.2], [-0.5, 0.3], [0.7, -0.7]])
    rolls, pitches = np.radians([3.0, -9.0, 12.0]), np.radians([-5.0, 10.0, 0.0])
    px, vis = project_ground_point(offs, 3.0, rolls, pitches, cam)
    assert vis.all()
    back = pixel_to_ground_offset(px, np.full(3, 3.0), rolls, pitches, cam)
    assert np.allclose(back, offs, rtol=2e-3)
    # Level: the compensated conversion reduces to Eqs. 10-13.
    pxl, _ = project_ground_point(offs, 3.0, 0.0, 0.0, cam)
    assert np.allclose(pixel_to_ground_offset(pxl, 3.0, 0.0, 0.0, cam), pixel_to_metric_level(pxl, 3.0, cam))


def test_uncompensated_conversion_is_badly_off_when_tilted():
    cam = DownwardCamera()
    off = np.array([0.3, -0.2])
    px, _ = project_ground_point(off, 2.54, 0.0, np.radians(10), cam)
    raw = pixel_to_metric_level(px, 2.54, cam)
    assert np.linalg.norm(raw - off) > 0.4  # about h tan(10 deg)
    assert np.linalg.norm(pixel_to_ground_offset(px, 2.54, 0.0, np.radians(10), cam) - off) < 2e-3


def test_paper_eq14_exact_on_the_optical_axis_and_close_near_it():
    cam = DownwardCamera(thin_lens=False)
    h, th = 2.54, np.radians(12)
    # Positive pitch leans the camera to -x: the optical axis meets the ground at (-h tan th, 0).
    on_axis_pitch = paper_attitude_compensation(np.zeros(2), h, 0.0, th)
    on_axis_roll = paper_attitude_compensation(np.zeros(2), h, th, 0.0)
    assert np.allclose(on_axis_pitch, [-h * np.tan(th), 0.0]) and np.allclose(on_axis_roll, [0.0, h * np.tan(th)])
    px, _ = project_ground_point(np.array([-h * np.tan(th), 0.0]), h, 0.0, th, cam)
    assert np.allclose(px, 0.0, atol=1e-9)
    # Near the axis Eq. 14 is a good approximation (millimetres), far better than no compensation.
    for d in (-0.2, -0.1, 0.05, 0.1, 0.2):
        truth = np.array([-h * np.tan(th) + d, 0.0])
        px, _ = project_ground_point(truth, h, 0.0, th, cam)
        level = pixel_to_metric_level(px, h, cam)
        eq14 = paper_attitude_compensation(level, h, 0.0, th)
        assert abs(eq14[0] - truth[0]) < 0.01 < 0.5 < abs(level[0] - truth[0])


def test_range_compensation_and_height_rule():
    h, roll, pitch = 2.54, np.radians(11), np.radians(-7)
    beam = -attitude_matrix(roll, pitch)[:, 2]  # body -z in the world
    slant = h / -beam[2]
    assert np.isclose(compensate_range(slant, roll, pitch), h)
    assert np.isclose(corrected_height(4.0, 1.5, 0.8), 2.5)  # beam beside the vehicle: subtract it
    assert np.isclose(corrected_height(4.0, 1.5, 0.5), 4.0)  # beam on the vehicle
    assert np.allclose(corrected_height(np.array([4.0, 4.0]), 1.5, np.array([0.9, 0.1])), [2.5, 4.0])


def test_bad_inputs_raise():
    cam = DownwardCamera()
    with pytest.raises(ValueError, match="pixel error"):
        pixel_to_sensor_mm(np.zeros(3), cam)
    with pytest.raises(ValueError, match="focal_length_mm"):
        DownwardCamera(focal_length_mm=-1.0)
    with pytest.raises(ValueError, match="exceed the focal length"):
        pixel_to_metric_level([1.0, 1.0], 0.001, cam)
    with pytest.raises(ValueError, match="horizon"):
        pixel_to_ground_offset([0.0, 0.0], 2.0, 0.0, np.radians(95), cam)
