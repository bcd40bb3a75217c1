"""The landing world: platform motion, the range finder and the simulated detector."""

import numpy as np

from uadlib.landing.pixel_metric import DownwardCamera, project_ground_point
from uadlib.sim.landing.world import LandingSensorSpec, Platform, PlatformSpec, detect_platform, range_reading


def test_platform_motion_and_range_finder():
    spec = PlatformSpec(speed_mean=1.0, speed_ramp=0.1, yaw_rate_deg_s=0.0)
    pf = Platform(spec)
    for _ in range(100):
        pf.step(0.01)
    assert np.isclose(pf.position[0], 1.0 + 0.5 * 0.1 * 1.0, atol=2e-3)  # integrated v = 1 + 0.1 t
    over_roof = np.array([pf.position[0], 0.0, 4.0])
    assert np.isclose(range_reading(pf, over_roof, 0.0, 0.0), 4.0 - spec.height_m)
    beside = np.array([pf.position[0], 3.0, 4.0])
    assert np.isclose(range_reading(pf, beside, 0.0, 0.0), 4.0)
    tilted = range_reading(pf, beside, np.radians(10), 0.0)  # roll leans the beam to +y, off the roof
    assert np.isclose(tilted, 4.0 / np.cos(np.radians(10)))


def test_detector_sees_the_marker_where_the_projection_puts_it():
    cam, pf = DownwardCamera(), Platform(PlatformSpec())
    rng = np.random.default_rng(0)
    quiet = LandingSensorSpec(pixel_noise_px=(0.0, 0.0), dropout_prob=0.0)
    drone = np.array([-0.2, 0.3, 4.0])
    det = detect_platform(pf, drone, 0.0, 0.0, cam, quiet, 0.0, rng)
    px, _ = project_ground_point(pf.corners("small") - drone[:2], 4.0 - 1.5, 0.0, 0.0, cam)
    assert np.allclose(det["small"], np.concatenate([px.min(0), px.max(0)]))
    assert det["large"] is not None
    # Blackouts and heights beyond the marker's detection range give nothing.
    blackout = LandingSensorSpec(blackouts=((0.0, 1.0),))
    assert detect_platform(pf, drone, 0.0, 0.0, cam, blackout, 0.5, rng)["small"] is None
    assert detect_platform(pf, np.array([0.0, 0.0, 20.0]), 0.0, 0.0, cam, quiet, 0.0, rng)["small"] is None
