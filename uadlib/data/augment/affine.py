"""Random affine augmentation (rotation, scale, shear, translation) of an image and its boxes.

Boxes travel as corners ``(n, 4, 2)`` so one transform serves both tasks; afterwards detection
boxes become the axis-aligned hull of the moved corners, clipped to the image, and oriented boxes
stay parallelograms until the final minimum-area refit (:func:`uadlib.core.boxes.corners2xywhr`).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from uadlib.core.boxes import corners2xyxy, polygon_area, xyxy2corners

from ..geometry import clipped_bounds, visible_fraction
from .defaults import MAX_ASPECT, MIN_AREA_RATIO, MIN_BOX_SIDE, MIN_OBB_VISIBLE
from .letterbox import PAD_VALUE


def random_affine_matrix(
    rng: np.random.Generator,
    in_shape: tuple[int, int],
    out_shape: tuple[int, int],
    degrees: float = 0.0,
    translate: float = 0.1,
    scale: float = 0.5,
    shear: float = 0.0,
) -> np.ndarray:
    """A 2x3 matrix in continuous pixel coordinates (pixel ``i`` spans ``[i, i + 1)``).

    The input centre goes to the origin, is rotated and scaled, sheared, then moved to a random
    point within ``translate`` of the output centre.
    """
    a = math.radians(rng.uniform(-degrees, degrees))
    s = rng.uniform(1 - scale, 1 + scale)
    shx, shy = (math.tan(math.radians(rng.uniform(-shear, shear))) for _ in range(2))
    tx = rng.uniform(0.5 - translate, 0.5 + translate) * out_shape[1]
    ty = rng.uniform(0.5 - translate, 0.5 + translate) * out_shape[0]
    centre = np.array([[1, 0, -in_shape[1] / 2], [0, 1, -in_shape[0] / 2], [0, 0, 1]])
    # positive angle turns the image counter-clockwise on screen (y points down)
    rot = np.array([[s * math.cos(a), s * math.sin(a), 0], [-s * math.sin(a), s * math.cos(a), 0], [0, 0, 1]])
    shr = np.array([[1, shx, 0], [shy, 1, 0], [0, 0, 1]])
    move = np.array([[1, 0, tx], [0, 1, ty], [0, 0, 1]])
    return (move @ shr @ rot @ centre)[:2]


def warp_image(img: np.ndarray, matrix: np.ndarray, out_shape: tuple[int, int]) -> np.ndarray:
    """``cv2.warpAffine`` with ``matrix`` given in continuous coordinates.

    OpenCV maps pixel centres (integer coordinates) while boxes use pixel edges, so the
    translation is shifted by half a pixel: ``t' = t + A (0.5, 0.5) - (0.5, 0.5)``.
    """
    m = matrix.astype(np.float64).copy()
    m[:, 2] += m[:, :2] @ np.array([0.5, 0.5]) - 0.5
    return cv2.warpAffine(img, m, (out_shape[1], out_shape[0]), flags=cv2.INTER_LINEAR, borderValue=(PAD_VALUE,) * 3)


def apply_affine(corners: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Move (n, 4, 2) points by a 2x3 matrix."""
    return (corners @ matrix[:, :2].T + matrix[:, 2]).astype(np.float32)


def crop_boxes(task: str, corners: np.ndarray, area0: np.ndarray, region: tuple[float, float, float, float]):
    """Restrict boxes to the part of the canvas ``region`` (x1, y1, x2, y2) their image occupies.

    Detection boxes are cut to the region and dropped by the size / area-ratio rules; oriented
    boxes are not clipped (a cut rotated rectangle is no longer one) but dropped when less than
    ``MIN_OBB_VISIBLE`` of them lies inside. Returns the boolean keep mask and the new corners.
    """
    x1, y1, x2, y2 = region
    if len(corners) == 0:
        return np.zeros(0, bool), corners
    if task == "detect":
        # bounds of the (moved) box intersected with the region: tight even where a rotated box
        # pokes out of the image with a corner
        xyxy, nonempty = clipped_bounds(corners, region)
        w, h = xyxy[:, 2] - xyxy[:, 0], xyxy[:, 3] - xyxy[:, 1]
        aspect = np.maximum(w / (h + 1e-9), h / (w + 1e-9))
        keep = nonempty & (w > MIN_BOX_SIDE) & (h > MIN_BOX_SIDE) & (w * h > MIN_AREA_RATIO * area0)
        return keep & (aspect < MAX_ASPECT), xyxy2corners(xyxy)
    shifted = corners - np.array([x1, y1], dtype=np.float32)
    vis = visible_fraction(shifted, x2 - x1, y2 - y1)
    side_w = np.linalg.norm(corners[:, 1] - corners[:, 0], axis=1)
    side_h = np.linalg.norm(corners[:, 2] - corners[:, 1], axis=1)
    aspect = np.maximum(side_w / (side_h + 1e-9), side_h / (side_w + 1e-9))
    keep = (vis >= MIN_OBB_VISIBLE) & (np.minimum(side_w, side_h) > MIN_BOX_SIDE) & (aspect < MAX_ASPECT)
    return keep, corners


def random_affine(
    img: np.ndarray,
    cls: np.ndarray,
    corners: np.ndarray,
    area0: np.ndarray,
    rng: np.random.Generator,
    out_shape: tuple[int, int],
    task: str = "detect",
    degrees: float = 0.0,
    translate: float = 0.1,
    scale: float = 0.5,
    shear: float = 0.0,
):
    """Warp the image to ``out_shape`` and move, clip and filter its boxes.

    ``area0`` is each box's area before any cropping (at the current pixel scale); boxes keep
    their reference area scaled by the transform's area factor ``|det A|``, so a box is dropped
    when less than ``MIN_AREA_RATIO`` of it survives the crop.
    Returns ``(img, cls, corners, area0)``.
    """
    m = random_affine_matrix(rng, img.shape[:2], out_shape, degrees, translate, scale, shear)
    img = warp_image(img, m, out_shape)
    if len(corners) == 0:
        return img, cls, corners, area0
    corners = apply_affine(corners, m)
    area0 = area0 * abs(np.linalg.det(m[:, :2]))
    keep, corners = crop_boxes(task, corners, area0, (0.0, 0.0, float(out_shape[1]), float(out_shape[0])))
    return img, cls[keep], corners[keep], area0[keep]


def corner_area(task: str, corners: np.ndarray) -> np.ndarray:
    """Reference area of each box: hull area (detection) or polygon area (OBB)."""
    if task == "detect":
        xyxy = corners2xyxy(corners)
        return ((xyxy[:, 2] - xyxy[:, 0]) * (xyxy[:, 3] - xyxy[:, 1])).astype(np.float32)
    return polygon_area(corners).astype(np.float32)
