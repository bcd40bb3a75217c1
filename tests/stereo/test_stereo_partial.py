"""SGBM on parts of a frame: the windows by hand, and the regions' disparities against the whole frame's."""

from __future__ import annotations

import numpy as np
import pytest

from uadlib.stereo import SGBMConfig, compute_disparity, disparity_windows, partial_disparity
from uadlib.worlds.obstacles import Pose, StereoRig, car, person, pole, render_stereo, tree

CFG = SGBMConfig(num_disparities=64, block_size=5, min_texture=0.5)
SHAPE = (480, 640)


def test_a_window_grows_the_region_by_the_disparity_range_and_keeps_the_region():
    (win,) = disparity_windows([(200.0, 100.0, 300.0, 220.0)], SHAPE, CFG, pad=16)
    assert win.crop == (200 - 64 - 16, 100 - 16, 300 + 16, 220 + 16)
    assert win.keep == (200, 100, 300, 220)
    assert win.area == (316 - 120) * (236 - 84)


def test_fractional_regions_round_outwards_and_a_negative_min_disparity_widens_the_right_margin():
    cfg = SGBMConfig(min_disparity=-8, num_disparities=64)
    (win,) = disparity_windows([(200.4, 100.6, 299.2, 219.1)], SHAPE, cfg, pad=4)
    # left margin: pad + (min + num) = 4 + 56; right: pad + 8
    assert win.crop == (200 - 60, 100 - 4, 300 + 12, 220 + 4)
    assert win.keep == (200, 100, 300, 220)


def test_at_the_frames_edges_nothing_is_taken_off_and_a_narrow_window_is_widened():
    (win,) = disparity_windows([(0.0, 0.0, 20.0, 30.0)], SHAPE, CFG, pad=16)
    assert win.keep == (0, 0, 20, 30)  # the whole frame has the same edges
    least = 64 + 5 + 1
    assert win.crop == (0, 0, least, 30 + 16)  # 20 + 16 px is narrower than the disparity range
    (win,) = disparity_windows([(600.0, 400.0, 640.0, 480.0)], SHAPE, CFG, pad=16)
    assert win.crop == (600 - 80, 400 - 16, 640, 480)
    assert win.keep == (600, 400, 640, 480)


def test_overlapping_windows_merge_and_distant_ones_stay_apart():
    regions = [(200, 100, 260, 160), (280, 150, 330, 200), (560, 400, 600, 440)]
    wins = disparity_windows(regions, SHAPE, CFG, pad=16)
    assert len(wins) == 2
    merged = min(wins, key=lambda w: w.crop[0])
    assert merged.crop == (200 - 80, 100 - 16, 330 + 16, 200 + 16)
    assert merged.keep == (200, 100, 330, 200)
    # A chain: the second and third windows overlap, the first overlaps neither, but their merged
    # window reaches it, so all three are one.
    a, b, c = (100, 100, 120, 120), (200, 200, 220, 220), (260, 120, 280, 200)
    assert len(disparity_windows([a, b], SHAPE, CFG, pad=16)) == 2
    assert len(disparity_windows([a, c], SHAPE, CFG, pad=16)) == 2
    (win,) = disparity_windows([a, b, c], SHAPE, CFG, pad=16)
    assert win.keep == (100, 100, 280, 220)


def test_empty_outside_and_non_finite_regions_are_skipped():
    regions = [(10, 10, 10, 50), (700, 10, 800, 50), (np.nan, 0, 5, 5), (5, 5, np.inf, 9)]
    assert disparity_windows(regions, SHAPE, CFG) == []


@pytest.fixture(scope="module")
def pair():
    obstacles = [pole(-0.8, 2.5), tree(1.5, 7.0), car(-2.0, 11.0), person(0.6, 5.0)]
    frame = render_stereo(obstacles, StereoRig(), Pose(altitude=1.5), seed=5)
    return frame


def test_the_regions_disparities_are_the_whole_frames(pair):
    cfg = SGBMConfig(num_disparities=96, block_size=5, p1=24, p2=96, min_texture=0.5)
    whole = compute_disparity(pair.left, pair.right, cfg)
    regions = [(144, 100, 494, 380), *[tuple(b) for b in pair.boxes]]
    part = partial_disparity(pair.left, pair.right, regions, cfg, full_share=1.01)
    inside = np.zeros(SHAPE, bool)
    for x1, y1, x2, y2 in regions:
        inside[int(np.floor(y1)) : int(np.ceil(y2)), int(np.floor(x1)) : int(np.ceil(x2))] = True
    a, b = whole[inside], part[inside]
    assert np.mean(np.isfinite(a) == np.isfinite(b)) > 0.999
    both = np.isfinite(a) & np.isfinite(b)
    assert both.sum() > 0.5 * inside.sum()
    assert np.mean(a[both] == b[both]) > 0.995
    # Outside every window's kept part nothing was matched.
    kept = np.zeros(SHAPE, bool)
    for win in disparity_windows(regions, SHAPE, cfg):
        kept[win.keep[1] : win.keep[3], win.keep[0] : win.keep[2]] = True
    assert np.isnan(part[~kept]).all()
    assert kept[inside].all()


def test_windows_covering_most_of_the_frame_match_it_whole(pair):
    regions = [(0, 0, 600, 460)]
    np.testing.assert_array_equal(
        partial_disparity(pair.left, pair.right, regions, CFG), compute_disparity(pair.left, pair.right, CFG)
    )


def test_no_region_is_no_match_at_all(pair):
    assert np.isnan(partial_disparity(pair.left, pair.right, [], CFG)).all()


def test_images_of_different_shapes_are_refused(pair):
    with pytest.raises(ValueError, match="same shape"):
        partial_disparity(pair.left, pair.right[:-1], [(0, 0, 10, 10)], CFG)
