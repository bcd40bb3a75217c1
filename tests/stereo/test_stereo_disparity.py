"""SGBM disparity and depth = f·B/d on ray-cast rectified pairs with an analytic disparity."""

import numpy as np
import pytest

from uadlib.stereo import SGBMConfig, compute_disparity, depth_from_disparity, depth_sigma
from uadlib.stereo.disparity import block_texture
from uadlib.worlds.stereo_scenes import FrontoParallelBox, render_rectified_pair

F, B = 600.0, 0.12
SIZE = (480, 360)
PRINCIPAL = (240.0, 180.0)
# Non-integer disparities: box 72/4.3 = 16.74 px, background 72/11.7 = 6.15 px.
BOX = FrontoParallelBox(z=4.3, x_range=(-0.5, 0.5), y_range=(-0.4, 0.4))
BG_Z = 11.7
# OpenCV's SGBM interpolates the sub-pixel disparity with a bias towards whole pixels ("pixel
# locking"); on fronto-parallel planes it reaches about ±0.25 px, measured on these renders.
DISPARITY_TOL = 0.3


@pytest.fixture(scope="module")
def scene():
    left, right, depth = render_rectified_pair(F, PRINCIPAL, B, SIZE, BG_Z, (BOX,), seed=3)
    disp = compute_disparity(left, right, SGBMConfig(num_disparities=32, block_size=5))
    return left, right, depth, disp


def test_depth_from_disparity_formula():
    d = np.array([[18.0, 7.2, 0.0], [np.nan, -1.0, 36.0]], np.float32)
    z = depth_from_disparity(d, F, B)
    assert np.allclose(z[0, :2], [4.0, 10.0]) and np.isclose(z[1, 2], 2.0)
    assert np.isnan(z[0, 2]) and np.isnan(z[1, 0]) and np.isnan(z[1, 1])


def test_depth_from_disparity_rejects_bad_camera():
    with pytest.raises(ValueError, match="positive"):
        depth_from_disparity(np.ones(3), 0.0, B)


def test_renderer_is_shifted_by_analytic_disparity():
    """A plane at depth Z: right(u) = left(u + f·B/Z) for an integer disparity."""
    z = F * B / 8.0
    left, right, depth = render_rectified_pair(F, PRINCIPAL, B, SIZE, z)
    assert np.all(depth == z)
    diff = right[:, 20:-20].astype(int) - left[:, 28:-12].astype(int)
    assert np.abs(diff).max() <= 1


def test_sgbm_disparity_matches_analytic(scene):
    _, _, depth, disp = scene
    for z in (BOX.z, BG_Z):
        region = (depth == z) & np.isfinite(disp)
        true_d = F * B / z
        assert region.sum() > 2000
        assert abs(np.median(disp[region]) - true_d) < DISPARITY_TOL
        # Nearly every matched pixel is within a pixel of the truth (no gross mismatches).
        assert np.mean(np.abs(disp[region] - true_d) < 1.0) > 0.97


def test_depth_within_stated_tolerance(scene):
    """Depth error follows from the disparity error: |ΔZ|/Z ≈ |Δd|/d, 1.8 % for the box here."""
    _, _, depth, disp = scene
    z = depth_from_disparity(disp, F, B)
    box = (depth == BOX.z) & np.isfinite(z)
    rel = abs(np.median(z[box]) - BOX.z) / BOX.z
    assert rel < DISPARITY_TOL / (F * B / BOX.z)
    assert np.isfinite(z).mean() > 0.8  # the unmatched left border and occlusions are masked


def test_invalid_pixels_are_nan(scene):
    _, _, _, disp = scene
    # The left border (x < min_disparity + num_disparities) cannot be matched.
    assert np.all(np.isnan(disp[:, :20]))


def test_sgbm_config_validation_and_penalties():
    with pytest.raises(ValueError, match="multiple of 16"):
        SGBMConfig(num_disparities=40)
    with pytest.raises(ValueError, match="odd"):
        SGBMConfig(block_size=4)
    with pytest.raises(ValueError, match="mode"):
        SGBMConfig(mode="fast")
    with pytest.raises(ValueError, match="p1 < p2"):
        SGBMConfig(p1=100, p2=50)
    assert SGBMConfig(block_size=5).penalties(3) == (8 * 3 * 25, 32 * 3 * 25)


def test_compute_disparity_input_checks():
    a = np.zeros((20, 40), np.uint8)
    with pytest.raises(ValueError, match="same shape"):
        compute_disparity(a, np.zeros((20, 41), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        compute_disparity(a.astype(np.float32), a.astype(np.float32))


def test_depth_sigma_grows_quadratically():
    s = depth_sigma(np.array([5.0, 10.0]), F, B, 0.25)
    assert np.isclose(s[1] / s[0], 4.0)
    assert np.isclose(s[0], 25 * 0.25 / (F * B))


def test_block_texture_is_the_mean_horizontal_gradient():
    ramp = np.tile(np.arange(64, dtype=np.float64) * 3.0, (20, 1)).astype(np.uint8)  # dI/dx = 3 everywhere
    t = block_texture(ramp, 5)
    assert np.allclose(t[5:-5, 5:-5], 3.0)
    assert np.allclose(block_texture(np.full((20, 64), 90, np.uint8), 5), 0.0)


def test_min_texture_leaves_flat_regions_unmatched(scene):
    left, right, _, disp = scene
    flat = left.copy(), right.copy()
    for image in flat:
        image[:, :120] = 128  # a textureless band (a clear sky), the same in both views
    plain = compute_disparity(*flat, SGBMConfig(num_disparities=32, block_size=5))
    masked = compute_disparity(*flat, SGBMConfig(num_disparities=32, block_size=5, min_texture=0.5))
    band = (slice(None), slice(40, 110))
    assert np.isfinite(plain[band]).mean() > 0.2  # plain SGBM guesses in the band
    assert np.isfinite(masked[band]).mean() < 0.01
    kept = np.isfinite(masked)
    assert np.array_equal(masked[kept], plain[kept])  # the mask only removes matches
    assert kept[:, 200:].mean() > 0.8  # the textured part keeps its matches
    with pytest.raises(ValueError, match="min_texture"):
        SGBMConfig(min_texture=-1.0)
