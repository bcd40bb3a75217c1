"""ROI of Appendix A (Eq. A1) against a naive loop over its indices, Table 1 and Eqs. 1-2."""

import math

import numpy as np
import pytest

from uadlib.mapping import RegionOfInterest, VoxelMap, first_occupied, roi_points, roi_to_world, roi_volume_estimate
from uadlib.mapping.roi import roi_count

# Bigazzi et al. 2022, Table 1: depth (m) -> calculated voxels, at 0.5 m resolution and 24 deg FOV.
TABLE1 = {7: 81, 10: 139, 20: 443, 30: 915, 50: 2361, 70: 4477, 90: 7261, 120: 12699}
H_BEST = 0.5  # one voxel layer: the h_m that reproduces Table 1 (docs/mapping.md)


def _naive_a1(d, m, fov_deg, layers_z, extra_rings=0):
    """Eq. A1 with plain loops: rings n_i, arc index n_j, given layer heights (m)."""
    psi = math.radians(fov_deg)
    out = []
    for n_i in range(1, math.ceil(round(d / m, 9)) + 1 + extra_rings):
        top = math.ceil(round(n_i * psi / 2, 9))
        for n_j in range(-top, top + 1):
            for z in layers_z:
                out.append((n_i * m * math.sin(n_j / n_i), n_i * m * math.cos(n_j / n_i), z))
    return out


def _as_set(points):
    return {tuple(np.round(p, 9)) for p in np.asarray(points)}


@pytest.mark.parametrize("depth, paper", sorted(TABLE1.items()))
def test_table1_counts_within_12_percent(depth, paper):
    n = len(roi_points(depth, 0.5, 24.0, H_BEST))
    assert abs(n - paper) / paper < 0.12
    assert roi_count(depth, 0.5, 24.0, H_BEST) == n


@pytest.mark.parametrize("depth, paper", sorted(TABLE1.items()))
def test_table1_reproduced_exactly_with_one_extra_ring(depth, paper):
    assert len(roi_points(depth, 0.5, 24.0, H_BEST, radial_margin=1)) == paper


@pytest.mark.parametrize(
    "d, m, fov, h, vertical, layers",
    [
        (7.0, 0.5, 24.0, 0.5, "slab", [0.0]),
        (12.0, 1.0, 40.0, 2.0, "slab", [-0.5, 0.5]),
        (5.0, 0.5, 60.0, 1.5, "slab", [-0.5, 0.0, 0.5]),
        (6.0, 0.5, 24.0, 1.0, "a1", [-0.5, 0.0, 0.5]),
        (6.0, 0.5, 24.0, 0.0, "a1", [0.0]),
        (3.3, 0.3, 90.0, 0.9, "a1", [-0.6, -0.3, 0.0, 0.3, 0.6]),
    ],
)
def test_points_equal_naive_eq_a1(d, m, fov, h, vertical, layers):
    pts = roi_points(d, m, fov, h, vertical=vertical)
    ref = _naive_a1(d, m, fov, layers)
    assert len(pts) == len(ref)
    assert _as_set(pts) == _as_set(ref)


def test_counts_follow_the_volume_estimate():
    m, fov = 0.5, 24.0
    # The discretisation adds a term linear in depth, so the ratio tends to 1 as d / m grows.
    ratios = [roi_count(d, m, fov, m) / roi_volume_estimate(d, m, fov, m) for d in (20, 120, 400, 1500)]
    assert all(a > b for a, b in zip(ratios, ratios[1:]))
    assert ratios[-1] == pytest.approx(1.0, abs=0.01)
    # Closed form with the linear term: N = psi D^2 / 2 + (2 + psi / 2) D per layer, D = d / m.
    psi = math.radians(fov)
    for d in (30, 120):
        D = d / m
        assert roi_count(d, m, fov, m) == pytest.approx(psi * D**2 / 2 + (2 + psi / 2) * D, rel=0.01)
    # The height enters linearly: k voxel layers -> k times the points.
    one = roi_count(50, m, fov, m)
    for k in (2, 3, 4):
        assert roi_count(50, m, fov, k * m) == k * one


def test_h_sweep_one_layer_is_best():
    def worst_error(h):
        return max(abs(roi_count(d, 0.5, 24.0, h) - n) / n for d, n in TABLE1.items())

    sweep = {h: worst_error(h) for h in np.arange(0.0, 3.01, 0.25)}
    best = min(sweep.values())
    assert {h for h, e in sweep.items() if e == best} == {0.0, 0.25, 0.5}
    assert best < 0.12
    assert sweep[1.0] > 0.8  # two layers double the count


def test_nearest_first_ordering():
    for h in (0.5, 2.0):
        pts = roi_points(20.0, 0.5, 24.0, h)
        dist = np.linalg.norm(pts, axis=1)
        assert np.all(np.diff(dist) >= -1e-12)
    pts = roi_points(10.0, 0.5, 24.0, 0.5)
    np.testing.assert_allclose(pts[0], [0.0, 0.5, 0.0])  # ring 1, arc centre first
    # Ring radii are multiples of the resolution and the last ring is at ceil(d / m) * m.
    radii = np.hypot(pts[:, 0], pts[:, 1])
    np.testing.assert_allclose(radii / 0.5, np.round(radii / 0.5), atol=1e-9)
    assert radii.max() == pytest.approx(10.0)


def test_roi_to_world_eqs_1_2():
    body = np.array([[0.0, 5.0, 0.0], [1.0, 0.0, 0.5]])
    pos = np.array([10.0, 20.0, 30.0])
    np.testing.assert_allclose(roi_to_world(body, pos, 0.0), body + pos)
    # Facing east: forward -> +x, right -> south.
    np.testing.assert_allclose(
        roi_to_world(body, pos, math.pi / 2), [[15.0, 20.0, 30.0], [10.0, 19.0, 30.5]], atol=1e-12
    )
    psi = 0.7
    rz_inv = np.array([[math.cos(psi), math.sin(psi), 0], [-math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
    np.testing.assert_allclose(roi_to_world(body, pos, psi), body @ rz_inv.T + pos)


def test_query_returns_nearest_occupied_like_a_naive_loop():
    rng = np.random.default_rng(3)
    roi = RegionOfInterest(15.0, 0.5, 24.0, 1.0)
    for _ in range(10):
        vmap = VoxelMap(0.5)
        pos, yaw = rng.uniform(-50, 50, 3), rng.uniform(-math.pi, math.pi)
        world = roi.to_world(pos, yaw)
        vmap.insert_points(world[rng.choice(len(world), size=3, replace=False)])
        vmap.insert_points(pos + rng.uniform(-20, 20, size=(50, 3)))  # clutter around
        expected = -1
        for i, p in enumerate(world):  # the paper's loop: stop at the first occupied voxel
            if vmap.probability(p[None, :])[0] > 0.5:
                expected = i
                break
        hit = roi.query(vmap, pos, yaw)
        assert first_occupied(vmap, world) == expected == hit.index
        assert hit.occupied
        assert hit.distance_m == pytest.approx(np.linalg.norm(roi.body_points[expected]))
    assert not roi.query(VoxelMap(0.5), np.zeros(3), 0.0).occupied


def test_bad_arguments():
    with pytest.raises(ValueError, match="depth_m"):
        roi_points(0.0, 0.5, 24.0, 0.5)
    with pytest.raises(ValueError, match="fov_deg"):
        roi_points(7.0, 0.5, 200.0, 0.5)
    with pytest.raises(ValueError, match="height_m"):
        roi_points(7.0, 0.5, 24.0, -1.0)
    with pytest.raises(ValueError, match="vertical"):
        roi_points(7.0, 0.5, 24.0, 0.5, vertical="cube")
