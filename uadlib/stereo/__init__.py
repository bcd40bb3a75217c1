"""Stereo camera: Zhang calibration, rectification, SGBM disparity, depth, target ranging and point clouds.

Deployment side: numpy and OpenCV only. See docs/stereo.md.
"""

from uadlib.stereo.calib_io import CalibrationFileError, load_calibration, save_calibration
from uadlib.stereo.calibration import (
    RADIAL_K1K2,
    CameraCalibration,
    StereoCalibration,
    calibrate_camera,
    calibrate_stereo,
    detect_stereo_views,
    rectify,
)
from uadlib.stereo.chessboard import ChessboardSpec, find_chessboard_corners
from uadlib.stereo.disparity import SGBMConfig, compute_disparity, depth_from_disparity, depth_map, depth_sigma
from uadlib.stereo.partial import DisparityWindow, disparity_windows, partial_disparity
from uadlib.stereo.pointcloud import CAMERA_TO_BODY, camera_mount_rotation, camera_to_body, depth_to_points, pixel_rays
from uadlib.stereo.ranging import BoxRanges, box_depths, range_boxes
from uadlib.stereo.rectification import rectification_maps, rectify_pair, rectify_points

__all__ = [
    "CAMERA_TO_BODY",
    "RADIAL_K1K2",
    "BoxRanges",
    "CalibrationFileError",
    "CameraCalibration",
    "ChessboardSpec",
    "DisparityWindow",
    "SGBMConfig",
    "StereoCalibration",
    "box_depths",
    "calibrate_camera",
    "camera_mount_rotation",
    "camera_to_body",
    "calibrate_stereo",
    "compute_disparity",
    "depth_from_disparity",
    "depth_map",
    "depth_sigma",
    "depth_to_points",
    "detect_stereo_views",
    "disparity_windows",
    "find_chessboard_corners",
    "load_calibration",
    "partial_disparity",
    "pixel_rays",
    "range_boxes",
    "rectification_maps",
    "rectify",
    "rectify_pair",
    "rectify_points",
    "save_calibration",
]
