"""Zhang's camera calibration and stereo calibration via OpenCV (paper 002, Eqs. 1-3).

Per camera, ``cv2.calibrateCamera`` solves Eq. 1 (``m = A[R|T]M`` for every board view) in closed form
from the plane homographies and then refines intrinsics A, the radial distortion (k1, k2) and every
view's extrinsics (R_i, T_i) by Levenberg-Marquardt on the reprojection error of Eq. 3. The stereo step
keeps both cameras' intrinsics and estimates the rotation R and translation T from the left to the
right camera (``X_right = R X_left + T``), then rectification makes the epipolar lines horizontal.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from uadlib.stereo.chessboard import ChessboardSpec, find_chessboard_corners

# Paper 002 models radial distortion with k1, k2 only (Eq. 3); tangential terms and k3 stay zero.
RADIAL_K1K2 = cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3


@dataclass
class CameraCalibration:
    """One camera's intrinsics A, radial distortion (k1, k2) and the views' extrinsics (R_i, T_i) of
    paper 002 Eqs. 1-3.

    Attributes:
        K: 3x3 intrinsic matrix A.
        D: distortion (k1, k2, p1, p2, k3).
        rms: root-mean-square reprojection error over all corners, pixels.
        per_view_errors: RMS reprojection error of each view, pixels.
        rvecs, tvecs: board pose in each view.
    """

    K: np.ndarray
    D: np.ndarray
    rms: float
    per_view_errors: np.ndarray
    rvecs: list[np.ndarray] = field(default_factory=list)
    tvecs: list[np.ndarray] = field(default_factory=list)


@dataclass
class StereoCalibration:
    """A calibrated, rectified stereo rig (paper 002's camera calibration): the content of a
    calibration file.

    ``R``, ``T`` take left-camera coordinates to right-camera coordinates; ``R1``/``R2`` rotate each
    camera into the common rectified frame and ``P1``/``P2`` project from it; ``Q`` maps
    (u, v, disparity, 1) to homogeneous 3-D points in the rectified left frame.
    """

    image_size: tuple[int, int]
    K1: np.ndarray
    D1: np.ndarray
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    R1: np.ndarray
    R2: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Q: np.ndarray
    rms_left: float = float("nan")
    rms_right: float = float("nan")
    rms_stereo: float = float("nan")

    @property
    def baseline(self) -> float:
        """Distance between the optical centres, in the board's unit (metres)."""
        return float(np.linalg.norm(self.T))

    @property
    def focal_px(self) -> float:
        """Focal length of the rectified images, pixels."""
        return float(self.P1[0, 0])

    @property
    def principal_point(self) -> tuple[float, float]:
        """(cx, cy) of the rectified left image."""
        return float(self.P1[0, 2]), float(self.P1[1, 2])


def detect_views(images: Sequence[np.ndarray], spec: ChessboardSpec) -> list[np.ndarray | None]:
    """Sub-pixel corners of each image (None where the board was not found)."""
    return [find_chessboard_corners(image, spec) for image in images]


def detect_stereo_views(
    left_images: Sequence[np.ndarray], right_images: Sequence[np.ndarray], spec: ChessboardSpec
) -> tuple[list[np.ndarray], list[np.ndarray], list[int]]:
    """Corners of the image pairs where both cameras see the whole board.

    Returns:
        (left_points, right_points, used) with ``used`` the indices of the kept pairs.
    """
    if len(left_images) != len(right_images):
        raise ValueError(f"got {len(left_images)} left images but {len(right_images)} right images")
    left_pts, right_pts, used = [], [], []
    for i, (li, ri) in enumerate(zip(left_images, right_images)):
        lc, rc = find_chessboard_corners(li, spec), find_chessboard_corners(ri, spec)
        if lc is not None and rc is not None:
            left_pts.append(lc)
            right_pts.append(rc)
            used.append(i)
    return left_pts, right_pts, used


def calibrate_camera(
    image_points: Sequence[np.ndarray],
    spec: ChessboardSpec,
    image_size: tuple[int, int],
    flags: int = RADIAL_K1K2,
) -> CameraCalibration:
    """Zhang calibration of one camera from detected corners.

    Args:
        image_points: per view, (N, 2) corners in ``spec.object_points()`` order.
        spec: the board (its square size sets the unit of the translations).
        image_size: (W, H) in pixels.
        flags: OpenCV calibration flags; the default estimates k1, k2 only, as in Eq. 3.
    Raises:
        ValueError: fewer than 3 views, or a view with the wrong number of corners.
    """
    pts = _check_views(image_points, spec, "image_points")
    obj = [spec.object_points()] * len(pts)
    # OpenCV allocates the camera matrix and distortion outputs when given None; its stubs type them as required
    rms, K, D, rvecs, tvecs, _, _, per_view = cv2.calibrateCameraExtended(  # type: ignore[call-overload]
        obj, pts, tuple(image_size), None, None, flags=flags
    )
    return CameraCalibration(
        K=K,
        D=D.ravel(),
        rms=float(rms),
        per_view_errors=per_view.ravel(),
        rvecs=[r.ravel() for r in rvecs],
        tvecs=[t.ravel() for t in tvecs],
    )


def _check_views(image_points: Sequence[np.ndarray], spec: ChessboardSpec, name: str) -> list[np.ndarray]:
    if len(image_points) < 3:
        raise ValueError(f"{name}: calibration needs at least 3 board views, got {len(image_points)}")
    out = []
    for i, p in enumerate(image_points):
        arr = np.asarray(p, np.float32).reshape(-1, 2)
        if arr.shape[0] != spec.n_corners:
            raise ValueError(f"{name}[{i}]: expected {spec.n_corners} corners, got {arr.shape[0]}")
        out.append(arr.reshape(-1, 1, 2))
    return out


def calibrate_stereo(
    left_points: Sequence[np.ndarray],
    right_points: Sequence[np.ndarray],
    spec: ChessboardSpec,
    image_size: tuple[int, int],
    flags: int = RADIAL_K1K2,
    alpha: float = 0.0,
) -> StereoCalibration:
    """Calibrate both cameras, then the rig's extrinsics, then rectify.

    Each camera is first calibrated on its own (better conditioned than a joint 20-parameter fit);
    ``cv2.stereoCalibrate`` then estimates R, T with the intrinsics fixed.

    Args:
        left_points, right_points: corners of the same board poses seen by each camera.
        alpha: rectification scaling, 0 keeps only valid pixels, 1 keeps every source pixel.
    """
    if len(left_points) != len(right_points):
        raise ValueError(
            f"left and right views must pair up, got {len(left_points)} left and {len(right_points)} right"
        )
    left = calibrate_camera(left_points, spec, image_size, flags)
    right = calibrate_camera(right_points, spec, image_size, flags)
    lp = _check_views(left_points, spec, "left_points")
    rp = _check_views(right_points, spec, "right_points")
    obj = [spec.object_points()] * len(lp)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-10)
    rms, _, _, _, _, R, T, _, _ = cv2.stereoCalibrate(
        obj,
        lp,
        rp,
        left.K,
        left.D,
        right.K,
        right.D,
        tuple(image_size),
        flags=cv2.CALIB_FIX_INTRINSIC,
        criteria=criteria,
    )
    return rectify(
        image_size,
        left.K,
        left.D,
        right.K,
        right.D,
        R,
        T.ravel(),
        alpha=alpha,
        rms_left=left.rms,
        rms_right=right.rms,
        rms_stereo=float(rms),
    )


def rectify(
    image_size: tuple[int, int],
    K1: np.ndarray,
    D1: np.ndarray,
    K2: np.ndarray,
    D2: np.ndarray,
    R: np.ndarray,
    T: np.ndarray,
    alpha: float = 0.0,
    **errors: float,
) -> StereoCalibration:
    """Rectification (``cv2.stereoRectify``, zero-disparity at infinity) of a calibrated rig.

    Extra keyword arguments ``rms_left``, ``rms_right``, ``rms_stereo`` are stored as they are.
    """
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(
        K1,
        D1,
        K2,
        D2,
        tuple(image_size),
        R,
        np.asarray(T, np.float64).reshape(3, 1),
        flags=cv2.CALIB_ZERO_DISPARITY,
        alpha=alpha,
    )
    return StereoCalibration(
        image_size=(int(image_size[0]), int(image_size[1])),
        K1=np.asarray(K1, np.float64),
        D1=np.asarray(D1, np.float64).ravel(),
        K2=np.asarray(K2, np.float64),
        D2=np.asarray(D2, np.float64).ravel(),
        R=np.asarray(R, np.float64),
        T=np.asarray(T, np.float64).ravel(),
        R1=R1,
        R2=R2,
        P1=P1,
        P2=P2,
        Q=Q,
        **errors,
    )
