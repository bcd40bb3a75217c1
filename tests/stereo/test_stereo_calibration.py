"""Zhang calibration on synthetically rendered chessboard views with known intrinsics and extrinsics."""

import cv2
import numpy as np
import pytest

from uadlib.stereo import (
    ChessboardSpec,
    calibrate_camera,
    calibrate_stereo,
    detect_stereo_views,
    find_chessboard_corners,
    rectification_maps,
    rectify_pair,
    rectify_points,
)
from uadlib.worlds.stereo_scenes import (
    camera_rays,
    chessboard_texture,
    look_at_board_poses,
    project_board,
    render_board_view,
)

SIZE = (640, 480)
SPEC = ChessboardSpec(cols=9, rows=6, square_size=0.03)
K1 = np.array([[600.0, 0, 320.0], [0, 600.0, 240.0], [0, 0, 1]])
D1 = np.array([-0.12, 0.03, 0, 0, 0])  # mild barrel distortion: ~6 px at the image corners
K2 = np.array([[605.0, 0, 325.0], [0, 605.0, 236.0], [0, 0, 1]])
D2 = np.array([-0.10, 0.02, 0, 0, 0])
R_TRUE, _ = cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))
T_TRUE = np.array([-0.12, 0.002, 0.001])  # the right camera 120 mm to the right (paper 002 Table 1)


@pytest.fixture(scope="module")
def stereo_views():
    """14 board poses seen by both cameras of the rig (X_right = R X_left + T)."""
    tex = chessboard_texture(SPEC, px_per_square=64)
    rays1, rays2 = camera_rays(K1, D1, SIZE), camera_rays(K2, D2, SIZE)
    poses = look_at_board_poses(SPEC, 14, np.random.default_rng(0))
    left, right, truth = [], [], []
    for rvec, tvec in poses:
        Rb, _ = cv2.Rodrigues(rvec)
        rvec2, _ = cv2.Rodrigues(R_TRUE @ Rb)
        tvec2 = R_TRUE @ tvec + T_TRUE
        left.append(render_board_view(tex, rays1, rvec, tvec, SIZE))
        right.append(render_board_view(tex, rays2, rvec2, tvec2, SIZE))
        truth.append(project_board(SPEC, K1, D1, rvec, tvec))
    return left, right, truth


def test_object_points_grid():
    pts = SPEC.object_points()
    assert pts.shape == (54, 3)
    assert np.allclose(pts[1] - pts[0], [0.03, 0, 0]) and np.allclose(pts[9] - pts[0], [0, 0.03, 0])
    assert np.all(pts[:, 2] == 0)


def test_spec_rejects_bad_board():
    with pytest.raises(ValueError, match="square_size"):
        ChessboardSpec(9, 6, 0.0)
    with pytest.raises(ValueError, match="2x2"):
        ChessboardSpec(1, 6, 0.03)


def test_rendered_corners_match_projection(stereo_views):
    """The renderer and the detector agree with cv2.projectPoints to a small fraction of a pixel."""
    left, _, truth = stereo_views
    errs = []
    for image, gt in zip(left, truth):
        corners = find_chessboard_corners(image, SPEC)
        if corners is not None:
            errs.append(np.linalg.norm(corners - gt, axis=1))
    errs = np.concatenate(errs)
    assert len(errs) >= 10 * SPEC.n_corners
    assert errs.mean() < 0.12 and errs.max() < 0.3


def test_subpixel_refinement_helps(stereo_views):
    left, _, truth = stereo_views
    e_coarse, e_fine = [], []
    for image, gt in zip(left, truth):
        coarse = find_chessboard_corners(image, SPEC, refine=False)
        if coarse is None:
            continue
        fine = find_chessboard_corners(image, SPEC, refine=True)
        e_coarse.append(np.linalg.norm(coarse - gt, axis=1).mean())
        e_fine.append(np.linalg.norm(fine - gt, axis=1).mean())
    assert np.mean(e_fine) < 0.85 * np.mean(e_coarse)


def test_no_board_returns_none():
    assert find_chessboard_corners(np.full((240, 320), 128, np.uint8), SPEC) is None


def test_mono_calibration_recovers_intrinsics(stereo_views):
    left, _, _ = stereo_views
    pts = [c for c in (find_chessboard_corners(im, SPEC) for im in left) if c is not None]
    cam = calibrate_camera(pts, SPEC, SIZE)
    assert abs(cam.K[0, 0] / K1[0, 0] - 1) < 0.01
    assert abs(cam.K[1, 1] / K1[1, 1] - 1) < 0.01
    assert np.allclose(cam.K[:2, 2], K1[:2, 2], atol=2.0)
    assert abs(cam.D[0] - D1[0]) < 0.01 and abs(cam.D[1] - D1[1]) < 0.02
    assert np.all(cam.D[2:] == 0)  # radial-only model (paper 002 Eq. 3)
    assert cam.rms < 0.5 and np.all(cam.per_view_errors < 0.5)


def test_calibrate_camera_input_errors():
    pts = [np.zeros((54, 2))] * 2
    with pytest.raises(ValueError, match="at least 3"):
        calibrate_camera(pts, SPEC, SIZE)
    with pytest.raises(ValueError, match=r"image_points\[1\]: expected 54 corners, got 10"):
        calibrate_camera([np.zeros((54, 2)), np.zeros((10, 2)), np.zeros((54, 2))], SPEC, SIZE)


@pytest.fixture(scope="module")
def stereo_calib(stereo_views):
    left, right, _ = stereo_views
    lp, rp, used = detect_stereo_views(left, right, SPEC)
    assert len(used) >= 10
    return calibrate_stereo(lp, rp, SPEC, SIZE), lp, rp


def test_stereo_extrinsics_recovered(stereo_calib):
    calib, _, _ = stereo_calib
    assert abs(calib.baseline / np.linalg.norm(T_TRUE) - 1) < 0.01
    rot_err = np.linalg.norm(cv2.Rodrigues(calib.R @ R_TRUE.T)[0])
    assert np.degrees(rot_err) < 0.2
    assert abs(calib.K2[0, 0] / K2[0, 0] - 1) < 0.01
    assert max(calib.rms_left, calib.rms_right, calib.rms_stereo) < 0.5


def test_rectification_aligns_rows(stereo_calib):
    """After rectification a board corner has the same row in both images (and positive disparity)."""
    calib, lp, rp = stereo_calib
    dy, disp = [], []
    for a, b in zip(lp, rp):
        ra, rb = rectify_points(a, calib, "left"), rectify_points(b, calib, "right")
        dy.append(ra[:, 1] - rb[:, 1])
        disp.append(ra[:, 0] - rb[:, 0])
    assert np.abs(np.concatenate(dy)).max() < 0.5
    assert np.all(np.concatenate(disp) > 0)
    # Rectified projection matrices: same focal length, right one shifted by -f·B.
    assert np.isclose(calib.P2[0, 3], -calib.P2[0, 0] * calib.baseline, rtol=1e-6)


def test_rectification_maps_on_images(stereo_calib, stereo_views):
    """The remapped images themselves have row-aligned corners."""
    calib, _, _ = stereo_calib
    left, right, _ = stereo_views
    maps = rectification_maps(calib)
    assert maps.image_size == SIZE
    rows = []
    for li, ri in zip(left[:4], right[:4]):
        rl, rr = rectify_pair(li, ri, maps)
        cl, cr = find_chessboard_corners(rl, SPEC), find_chessboard_corners(rr, SPEC)
        if cl is not None and cr is not None:
            rows.append(np.abs(cl[:, 1] - cr[:, 1]))
    assert rows and np.concatenate(rows).mean() < 0.3


def test_rectify_pair_rejects_wrong_size(stereo_calib):
    calib, _, _ = stereo_calib
    maps = rectification_maps(calib)
    with pytest.raises(ValueError, match="left image is 320x240"):
        rectify_pair(np.zeros((240, 320), np.uint8), np.zeros((480, 640), np.uint8), maps)
