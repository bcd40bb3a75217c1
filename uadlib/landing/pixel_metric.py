"""Pixel error -> metric error for a down-looking camera without gimbal (paper 004, Section 2.6).

Conventions used throughout ``uadlib.landing``:

* World frame: x, y horizontal, z up (gravity along -z). The attitude of the vehicle is
  ``R_wb = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, so the thrust direction ``R_wb @ e_z`` is
  ``(cos(roll) sin(pitch), -sin(roll), cos(roll) cos(pitch))`` for zero yaw, which is exactly the
  virtual-input split of paper 004 (u_x, u_y, u_z). Positive pitch leans the body's up axis towards
  +x; positive roll leans it towards -y.
* Camera: rigidly mounted, looking along body -z. Image columns (u, sensor width) run along body +y,
  image rows (v, sensor height) along body +x; as in the paper the Y offset comes from the image
  width. Pixel errors are measured from the image centre of the *processed* (network input) image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Camera axes expressed in the body frame (columns: x_c, y_c, z_c).
_R_BODY_CAM = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class DownwardCamera:
    """Intrinsics of the landing camera, with the defaults of paper 004 Table 1 and Section 4.3.

    The paper gives f = 3.35 mm, a 2592 x 1944 sensor and a 640 x 480 network input, but no pixel
    size; 2.2 um is an assumption (a common value for 5 MP sensors of that format).

    Attributes:
        focal_length_mm: f_c.
        pixel_size_um: physical pixel pitch (p_x along the width, p_y along the height).
        sensor_resolution: (width, height) of the original image, M in Eq. 10.
        image_resolution: (width, height) of the processed image the detector sees, M' in Eq. 10.
        thin_lens: use the thin-lens image distance of Eq. 11 (True, as the paper) or a pinhole
            whose image plane sits at f (False).
    """

    focal_length_mm: float = 3.35
    pixel_size_um: tuple[float, float] = (2.2, 2.2)
    sensor_resolution: tuple[int, int] = (2592, 1944)
    image_resolution: tuple[int, int] = (640, 480)
    thin_lens: bool = True

    def __post_init__(self) -> None:
        values: dict[str, list[float]] = {
            "focal_length_mm": [self.focal_length_mm],
            "pixel_size_um": list(self.pixel_size_um),
            "sensor_resolution": list(self.sensor_resolution),
            "image_resolution": list(self.image_resolution),
        }
        for name, vals in values.items():
            if len(vals) not in (1, 2) or any(not np.isfinite(v) or v <= 0 for v in vals):
                raise ValueError(f"DownwardCamera.{name} must be positive and finite, got {vals}")

    def sensor_error_per_pixel_mm(self) -> np.ndarray:
        """Size on the sensor (mm) of one processed-image pixel along (u, v): (M / M') p 1e-3, Eq. 10."""
        scale = np.asarray(self.sensor_resolution, float) / np.asarray(self.image_resolution, float)
        return scale * np.asarray(self.pixel_size_um, float) * 1e-3

    def image_distance_mm(self, object_distance_m: np.ndarray | float) -> np.ndarray:
        """Distance lens -> image plane: v from 1/h + 1/v = 1/f (Eq. 11), or f for a pinhole."""
        h_mm = np.asarray(object_distance_m, float) * 1e3
        f = self.focal_length_mm
        if np.any(h_mm <= f):
            raise ValueError(f"object distance must exceed the focal length ({f} mm), got {object_distance_m}")
        return f * h_mm / (h_mm - f) if self.thin_lens else np.full_like(h_mm, f)


def attitude_matrix(roll: np.ndarray | float, pitch: np.ndarray | float, yaw: np.ndarray | float = 0.0) -> np.ndarray:
    """Body -> level-world rotation Rz(yaw) Ry(pitch) Rx(roll), broadcast over inputs -> (..., 3, 3)."""
    roll, pitch, yaw = np.broadcast_arrays(*(np.asarray(a, float) for a in (roll, pitch, yaw)))
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    rot = np.empty(roll.shape + (3, 3))
    rot[..., 0, 0] = cy * cp
    rot[..., 0, 1] = cy * sp * sr - sy * cr
    rot[..., 0, 2] = cy * sp * cr + sy * sr
    rot[..., 1, 0] = sy * cp
    rot[..., 1, 1] = sy * sp * sr + cy * cr
    rot[..., 1, 2] = sy * sp * cr - cy * sr
    rot[..., 2, 0] = -sp
    rot[..., 2, 1] = cp * sr
    rot[..., 2, 2] = cp * cr
    return rot


def _as_pixels(pixel_error: np.ndarray) -> np.ndarray:
    eps = np.asarray(pixel_error, float)
    if eps.shape[-1:] != (2,):
        raise ValueError(f"pixel error must have shape (..., 2) = (u, v), got {eps.shape}")
    return eps


def pixel_to_sensor_mm(pixel_error: np.ndarray, camera: DownwardCamera) -> np.ndarray:
    """Eq. 10: processed-image pixel error (..., 2) -> error on the sensor in mm (R_x, R_y)."""
    return _as_pixels(pixel_error) * camera.sensor_error_per_pixel_mm()


def sensor_to_metric(sensor_error_mm: np.ndarray, height_m: np.ndarray | float, camera: DownwardCamera) -> np.ndarray:
    """Eqs. 11-13: sensor error (mm) -> metric offset (m) on a plane h below a level camera.

    With the thin lens this is P = R (h - f) / f; with a pinhole P = R h / f.
    """
    h = np.asarray(height_m, float)[..., None]
    v = camera.image_distance_mm(h)
    return np.asarray(sensor_error_mm, float) * h / v


def pixel_to_metric_level(pixel_error: np.ndarray, height_m: np.ndarray | float, camera: DownwardCamera) -> np.ndarray:
    """Eqs. 10-13 with no attitude compensation -> body-frame offset (..., 2) = (x, y) in metres."""
    p_cam = sensor_to_metric(pixel_to_sensor_mm(pixel_error, camera), height_m, camera)
    return p_cam[..., ::-1]  # (u, v) -> body (y, x) -> (x, y)


def pixel_to_ground_offset(
    pixel_error: np.ndarray,
    height_m: np.ndarray | float,
    roll: np.ndarray | float,
    pitch: np.ndarray | float,
    camera: DownwardCamera,
    yaw: np.ndarray | float = 0.0,
) -> np.ndarray:
    """Attitude-compensated conversion: horizontal offset (..., 2) of the target from the nadir point.

    The pixel's ray (R_u, R_v, v) from Eqs. 10-11 is rotated by the measured attitude and intersected
    with the horizontal plane ``height_m`` below the camera, so roll and pitch are compensated
    exactly (the paper's Eq. 14 is a per-axis approximation, see :func:`paper_attitude_compensation`).
    At zero attitude this reduces to Eq. 13. ``height_m`` is the vertical height above the target
    plane (see :func:`compensate_range` and :func:`corrected_height`); with the thin lens the image
    distance is taken at that height, a relative error below f / h (0.13 % at 2.5 m).
    """
    sensor = pixel_to_sensor_mm(pixel_error, camera)
    h = np.asarray(height_m, float)
    shape = np.broadcast_shapes(sensor.shape[:-1], h.shape, np.shape(roll), np.shape(pitch), np.shape(yaw))
    h = np.broadcast_to(h, shape)
    ray_c = np.concatenate([np.broadcast_to(sensor, shape + (2,)), camera.image_distance_mm(h)[..., None]], axis=-1)
    ray_w = np.einsum("...ij,jk,...k->...i", attitude_matrix(roll, pitch, yaw), _R_BODY_CAM, ray_c)
    down = -ray_w[..., 2]
    if np.any(down <= 0):
        raise ValueError("a pixel ray points at or above the horizon for the given attitude; no ground intersection")
    return h[..., None] * ray_w[..., :2] / down[..., None]


def project_ground_point(
    offset_xy: np.ndarray,
    height_m: np.ndarray | float,
    roll: np.ndarray | float,
    pitch: np.ndarray | float,
    camera: DownwardCamera,
    yaw: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Forward model: pixel error (..., 2) of a point ``offset_xy`` from the nadir, ``height_m`` below.

    Returns ``(pixel_error, visible)``; ``visible`` is True where the point is in front of the camera
    and inside the processed image; points behind the camera get NaN pixels. Used to synthesise
    detections for tests and simulation.
    """
    h = np.asarray(height_m, float)
    off = np.asarray(offset_xy, float)
    shape = np.broadcast_shapes(off.shape[:-1], h.shape)
    point_w = np.concatenate([np.broadcast_to(off, shape + (2,)), np.broadcast_to(-h, shape)[..., None]], axis=-1)
    point_c = np.einsum("ji,...kj,...k->...i", _R_BODY_CAM, attitude_matrix(roll, pitch, yaw), point_w)
    depth = point_c[..., 2]
    in_front = depth > camera.focal_length_mm * 1e-3
    safe_depth = np.where(in_front, depth, 1.0)
    v = camera.image_distance_mm(np.maximum(safe_depth, camera.focal_length_mm * 2e-3))
    pixels = v[..., None] * point_c[..., :2] / safe_depth[..., None] / camera.sensor_error_per_pixel_mm()
    pixels = np.where(in_front[..., None], pixels, np.nan)
    half = np.asarray(camera.image_resolution, float) / 2
    with np.errstate(invalid="ignore"):
        visible = in_front & np.all(np.abs(pixels) <= half, axis=-1)
    return pixels, visible


def paper_attitude_compensation(
    offset_level_xy: np.ndarray, height_m: np.ndarray | float, roll: np.ndarray | float, pitch: np.ndarray | float
) -> np.ndarray:
    """Eq. 14 of paper 004, per axis: P_c = P_u / cos(theta) -/+ P_h with P_h = h_c tan(theta).

    The printed equation lost its fraction bars and signs in extraction; this reading is exact for a
    target on the optical axis and close to the exact conversion near it (millimetres within 0.2 m
    of the axis at 2.5 m and 12 degrees); its error grows away from the axis. The sign of P_h
    follows this module's conventions (pitch leans the camera towards -x, roll towards +y).
    Roll and pitch are treated independently, which the exact :func:`pixel_to_ground_offset` does
    not need.
    """
    off = np.asarray(offset_level_xy, float)
    h = np.asarray(height_m, float)
    pitch, roll = np.asarray(pitch, float), np.asarray(roll, float)
    x = off[..., 0] / np.cos(pitch) - h * np.tan(pitch)
    y = off[..., 1] / np.cos(roll) + h * np.tan(roll)
    return np.stack([x, y], axis=-1)


def compensate_range(range_m: np.ndarray | float, roll: np.ndarray | float, pitch: np.ndarray | float) -> np.ndarray:
    """Vertical height from a body-fixed range finder over flat ground: d cos(roll) cos(pitch)."""
    return np.asarray(range_m, float) * np.cos(roll) * np.cos(pitch)


def corrected_height(
    height_m: np.ndarray | float,
    platform_height_m: float,
    lateral_error_m: np.ndarray | float,
    threshold_m: float = 0.7,
) -> np.ndarray:
    """h_c of Section 2.6: subtract the vehicle height when the straight-line error exceeds 0.7 m.

    Far from the target the range beam hits the road beside the vehicle, so the height above the
    target plane is the measured height minus the vehicle (platform) height; close to it the beam
    hits the platform itself.
    """
    h = np.asarray(height_m, float)
    return np.where(np.asarray(lateral_error_m, float) > threshold_m, h - platform_height_m, h)
