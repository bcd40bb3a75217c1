"""VoxelMap against a naive dict-of-tuples reference written from the OctoMap update rule."""

import math

import numpy as np
import pytest

from uadlib.mapping import OccupancyModel, Pose, VoxelMap
from uadlib.mapping.voxel_map import INDEX_MAX, INDEX_MIN, inflation_offsets, pack_keys, ray_free_keys, unpack_keys


def _logit(p):
    return math.log(p / (1 - p))


def _naive_insert(ref: dict, points, res, delta, lo, hi):
    """One scan: every distinct voxel gets one clamped update (plain Python loops)."""
    seen = set()
    for x, y, z in points:
        seen.add((math.floor(x / res), math.floor(y / res), math.floor(z / res)))
    for key in seen:
        ref[key] = min(max(ref.get(key, 0.0) + delta, lo), hi)


def test_pack_unpack_roundtrip_and_order():
    rng = np.random.default_rng(0)
    idx = rng.integers(INDEX_MIN, INDEX_MAX + 1, size=(500, 3))
    idx[0] = (INDEX_MIN, INDEX_MIN, INDEX_MIN)
    idx[1] = (INDEX_MAX, INDEX_MAX, INDEX_MAX)
    keys = pack_keys(idx)
    np.testing.assert_array_equal(unpack_keys(keys), idx)
    # Sorting by key equals sorting lexicographically by (x, y, z).
    np.testing.assert_array_equal(np.argsort(keys, kind="stable"), np.lexsort((idx[:, 2], idx[:, 1], idx[:, 0])))


def test_pack_rejects_out_of_range():
    with pytest.raises(ValueError, match="packable range"):
        pack_keys(np.array([[INDEX_MAX + 1, 0, 0]]))


def test_insert_and_lookup_match_naive_reference():
    rng = np.random.default_rng(1)
    res = 0.5
    vmap = VoxelMap(res)
    model = vmap.model
    lo, hi = _logit(model.clamp_min), _logit(model.clamp_max)
    ref: dict = {}
    for scan in range(12):
        pts = rng.uniform(-3, 3, size=(400, 3))
        hit = scan % 3 != 2  # two hit scans, then a miss scan
        delta = _logit(model.prob_hit) if hit else _logit(model.prob_miss)
        vmap.update_keys(vmap.keys_of(pts), delta)
        _naive_insert(ref, pts.tolist(), res, delta, lo, hi)
    assert len(vmap) == len(ref)
    got = dict(zip(map(tuple, unpack_keys(vmap.keys).tolist()), vmap.logodds_of_keys(vmap.keys).tolist()))
    assert got.keys() == ref.keys()
    for key, value in ref.items():
        assert got[key] == pytest.approx(value, abs=1e-5)
    queries = rng.uniform(-5, 5, size=(2000, 3))
    expected = []
    for x, y, z in queries.tolist():
        lo_k = ref.get((math.floor(x / res), math.floor(y / res), math.floor(z / res)), 0.0)
        expected.append(1.0 / (1.0 + math.exp(-lo_k)))
    np.testing.assert_allclose(vmap.probability(queries), expected, atol=1e-6)
    np.testing.assert_array_equal(vmap.occupied(queries), np.asarray(expected) > 0.5)


def test_one_update_per_voxel_per_scan():
    vmap = VoxelMap(1.0)
    vmap.insert_points(np.array([[0.1, 0.1, 0.1], [0.9, 0.9, 0.9], [0.5, 0.2, 0.7]]))
    assert len(vmap) == 1
    assert vmap.probability(np.array([[0.5, 0.5, 0.5]]))[0] == pytest.approx(0.7, abs=1e-6)


def test_log_odds_clamping():
    vmap = VoxelMap(0.5)
    p = np.array([[1.2, 3.4, 0.1]])
    for _ in range(20):
        vmap.insert_points(p)
    assert vmap.probability(p)[0] == pytest.approx(0.971, abs=1e-5)
    # Clamped, so a single miss now moves down from the clamp, not from 20 hits.
    vmap.update_keys(vmap.keys_of(p), vmap.model.miss_log)
    expected = 1 / (1 + math.exp(-(_logit(0.971) + _logit(0.4))))
    assert vmap.probability(p)[0] == pytest.approx(expected, abs=1e-5)
    for _ in range(30):
        vmap.update_keys(vmap.keys_of(p), vmap.model.miss_log)
    assert vmap.probability(p)[0] == pytest.approx(0.1192, abs=1e-5)
    assert not vmap.occupied(p)[0]


def test_occupancy_threshold_follows_hits_and_misses():
    # logit(0.7) = 0.847, logit(0.4) = -0.405: 1 hit + 2 misses is still > 0.5, 1 hit + 3 misses is not.
    vmap = VoxelMap(1.0)
    p = np.array([[0.5, 0.5, 0.5]])
    vmap.insert_points(p)
    for n_miss, occupied in ((1, True), (2, True), (3, False)):
        vmap.update_keys(vmap.keys_of(p), vmap.model.miss_log)
        assert bool(vmap.occupied(p)[0]) is occupied, n_miss
    assert not vmap.occupied(np.array([[10.0, 0, 0]]))[0]  # unknown = 0.5, not occupied
    strict = VoxelMap(1.0, OccupancyModel(threshold=0.75))
    strict.insert_points(p)
    assert not strict.occupied(p)[0]


def test_inflation_offsets_and_insert():
    assert inflation_offsets(0, 0, 1.0).tolist() == [[0, 0, 0]]
    assert len(inflation_offsets(1.0, 0.0, 1.0)) == 5  # plus-shaped disk of radius 1
    assert len(inflation_offsets(1.0, 1.0, 1.0)) == 15  # ... on three layers
    assert len(inflation_offsets(2.0, 0.0, 1.0)) == 13  # x^2 + y^2 <= 4
    vmap = VoxelMap(1.0)
    vmap.insert_points(np.array([[0.5, 0.5, 0.5]]), inflate_xy_m=1.0)
    occ = {tuple(c) for c in vmap.occupied_centers().tolist()}
    assert occ == {(0.5, 0.5, 0.5), (1.5, 0.5, 0.5), (-0.5, 0.5, 0.5), (0.5, 1.5, 0.5), (0.5, -0.5, 0.5)}


def test_inflated_map_takes_the_max():
    vmap = VoxelMap(1.0)
    vmap.insert_points(np.array([[0.5, 0.5, 0.5]]))
    vmap.insert_points(np.array([[0.5, 0.5, 0.5], [2.5, 0.5, 0.5]]))
    grown = vmap.inflated(1.0)
    # (1.5, 0.5) neighbours both: it takes the stronger (two-hit) value.
    two_hits = 1 / (1 + math.exp(-2 * _logit(0.7)))
    assert grown.probability(np.array([[1.5, 0.5, 0.5]]))[0] == pytest.approx(two_hits, abs=1e-5)
    assert grown.probability(np.array([[3.5, 0.5, 0.5]]))[0] == pytest.approx(0.7, abs=1e-5)
    assert len(vmap) == 2  # the source map is untouched


def test_free_space_along_a_ray():
    vmap = VoxelMap(0.5)
    origin = np.array([0.25, 0.25, 0.25])
    end = np.array([[5.25, 0.25, 0.25]])
    free = ray_free_keys(vmap, origin, end)
    np.testing.assert_array_equal(np.sort(unpack_keys(free)[:, 0]), np.arange(0, 10))
    vmap.insert_points(np.array([[2.1, 0.3, 0.3]]))  # an old obstacle on the ray
    vmap.insert_points(end, origin=origin, free_space=True)
    assert vmap.probability(np.array([[2.1, 0.3, 0.3]]))[0] == pytest.approx(
        1 / (1 + math.exp(-(_logit(0.7) + _logit(0.4)))), abs=1e-5
    )
    assert vmap.probability(end)[0] == pytest.approx(0.7, abs=1e-6)
    assert vmap.probability(np.array([[1.1, 0.3, 0.3]]))[0] == pytest.approx(0.4, abs=1e-6)


def test_max_range_drops_far_endpoints():
    vmap = VoxelMap(1.0)
    vmap.insert_points(np.array([[3.0, 0, 0], [30.0, 0, 0]]), origin=np.zeros(3), max_range=10.0)
    assert vmap.occupied(np.array([[3.0, 0, 0]]))[0]
    assert not vmap.occupied(np.array([[30.0, 0, 0]]))[0]


def test_insert_cloud_uses_pose_and_mount():
    vmap = VoxelMap(0.5)
    # Sensor 1 m forward of the body origin, point 4 m further forward; vehicle faces east at z = 10.
    pose = Pose.from_degrees([100.0, 200.0, 10.0], yaw_deg=90.0)
    vmap.insert_cloud(np.array([[0.0, 4.0, 0.0]]), pose, sensor_translation=np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(vmap.occupied_centers(), [[105.25, 200.25, 10.25]])


def test_clear_and_bad_input():
    vmap = VoxelMap(0.5)
    vmap.insert_points(np.ones((3, 3)))
    vmap.clear()
    assert len(vmap) == 0
    with pytest.raises(ValueError, match="NaN"):
        vmap.insert_points(np.array([[np.nan, 0, 0]]))
    with pytest.raises(ValueError, match="resolution"):
        VoxelMap(0.0)
    with pytest.raises(ValueError, match="origin"):
        vmap.insert_points(np.ones((1, 3)), free_space=True)
