"""Ground centre of a detected target from its image box, including boxes cut by the image border.

A detector reports the box of what it sees; near touchdown the landing marker overflows the view and
its box is clipped, so the box centre no longer marks the marker centre. When the target's size is
known, each clipped axis can still be solved from the edge that is in view. Axes follow
:mod:`uadlib.landing.pixel_metric` with zero yaw: image rows (v) run along world x, columns (u)
along world y.
"""

from __future__ import annotations

import numpy as np

from uadlib.landing.pixel_metric import DownwardCamera, pixel_to_ground_offset


def rotated_half_extent(length_m: float, width_m: float, heading_rad: float) -> np.ndarray:
    """Half extents (x, y) of the axis-aligned hull of a length x width rectangle turned by heading."""
    c, s = abs(np.cos(heading_rad)), abs(np.sin(heading_rad))
    return 0.5 * np.array([length_m * c + width_m * s, length_m * s + width_m * c])


def box_ground_centre(
    box: np.ndarray,
    height_m: float,
    roll: float,
    pitch: float,
    camera: DownwardCamera,
    half_extent_m: np.ndarray | None = None,
    margin_px: float = 0.5,
) -> np.ndarray | None:
    """Offset (x, y) of the target centre from the nadir, from a box (u1, v1, u2, v2) in pixels.

    Each box edge is back-projected (the mean of its two corners) onto the target plane
    ``height_m`` below; the centre is the mid-point of opposite edges. An edge within
    ``margin_px`` of the image border is clipped: with ``half_extent_m`` the centre on that axis
    is the other edge moved inwards by the half extent, without it (or with both edges clipped)
    the centre cannot be recovered and None is returned. Back-projecting the edges rather than the
    box centre also removes the perspective bias of a wide, tilted view.
    """
    box = np.asarray(box, float)
    if box.shape != (4,):
        raise ValueError(f"box must be (u1, v1, u2, v2), got shape {box.shape}")
    u1, v1, u2, v2 = box
    half = np.asarray(camera.image_resolution, float) / 2
    corners = np.array([[u1, v1], [u2, v1], [u1, v2], [u2, v2]])
    ground = pixel_to_ground_offset(corners, height_m, roll, pitch, camera)  # (4, 2) world (x, y)
    # Edge positions: rows v1 / v2 bound x, columns u1 / u2 bound y.
    x_lo, x_hi = ground[:2, 0].mean(), ground[2:, 0].mean()
    y_lo, y_hi = ground[[0, 2], 1].mean(), ground[[1, 3], 1].mean()
    cut_lo = np.array([v1 <= -half[1] + margin_px, u1 <= -half[0] + margin_px])
    cut_hi = np.array([v2 >= half[1] - margin_px, u2 >= half[0] - margin_px])
    lo, hi = np.array([x_lo, y_lo]), np.array([x_hi, y_hi])
    centre = 0.5 * (lo + hi)
    if not (cut_lo.any() or cut_hi.any()):
        return centre
    if half_extent_m is None or np.any(cut_lo & cut_hi):
        return None
    ext = np.broadcast_to(np.asarray(half_extent_m, float), (2,))
    centre = np.where(cut_hi, lo + ext, centre)
    return np.where(cut_lo, hi - ext, centre)
