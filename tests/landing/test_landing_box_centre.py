"""Ground centre of a target from its image box, untruncated and clipped by the image border."""

import numpy as np

from uadlib.landing.box_centre import box_ground_centre, rotated_half_extent
from uadlib.landing.pixel_metric import DownwardCamera, project_ground_point


def test_box_centre_untruncated_and_clipped():
    cam = DownwardCamera(thin_lens=False)
    centre, h, roll, pitch = np.array([0.25, -0.1]), 0.6, 0.03, -0.04
    half = 0.25
    corners = centre + np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * half
    px, _ = project_ground_point(corners, h, roll, pitch, cam)
    box = np.concatenate([px.min(0), px.max(0)])
    limit = np.tile(np.asarray(cam.image_resolution, float) / 2, 2)
    assert np.any(np.abs(box) > limit)  # at 0.6 m the 0.5 m marker overflows the 480-px height
    clipped = np.clip(box, -limit, limit)
    solved = box_ground_centre(clipped, h, roll, pitch, cam, rotated_half_extent(0.5, 0.5, 0.0))
    assert np.allclose(solved, centre, atol=0.01)
    assert box_ground_centre(clipped, h, roll, pitch, cam) is None  # no size known: unusable
    # Fully in view (higher up) the edges alone give the centre, size not needed.
    px, _ = project_ground_point(corners, 2.0, roll, pitch, cam)
    assert np.allclose(
        box_ground_centre(np.concatenate([px.min(0), px.max(0)]), 2.0, roll, pitch, cam), centre, atol=5e-3
    )
    # Both edges of an axis cut: nothing to solve from.
    assert box_ground_centre(np.array([-320.0, -240.0, 320.0, 0.0]), 1.0, 0, 0, cam, [0.25, 0.25]) is None
    assert np.allclose(rotated_half_extent(4.0, 1.8, np.pi / 2), [0.9, 2.0])
