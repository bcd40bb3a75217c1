"""The occupancy grid and the largest free rectangle against brute force."""

import itertools

import numpy as np
import pytest

from uadlib.avoid import AvoidanceConfig, OccupancyGrid, grid_cell_size, largest_free_rectangle, occupancy_grid


def brute_force(occupied, x_edges, y_edges, min_w=0.0, min_h=0.0):
    """Every rectangle of cells, checked cell by cell: (best area, all best rectangles)."""
    gh, gw = occupied.shape
    best, found = 0.0, []
    for t, b in itertools.combinations_with_replacement(range(gh), 2):
        for j0, j1 in itertools.combinations_with_replacement(range(gw), 2):
            if occupied[t : b + 1, j0 : j1 + 1].any():
                continue
            w = x_edges[j1 + 1] - x_edges[j0]
            h = y_edges[b + 1] - y_edges[t]
            if w < min_w or h < min_h:
                continue
            rect = (x_edges[j0], y_edges[t], x_edges[j1 + 1], y_edges[b + 1])
            if w * h > best:
                best, found = w * h, [rect]
            elif w * h == best:
                found.append(rect)
    return best, found


def _area(r):
    return (r[2] - r[0]) * (r[3] - r[1])


@pytest.mark.parametrize("seed", range(12))
def test_largest_rectangle_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    gh, gw = rng.integers(1, 8), rng.integers(1, 9)
    occupied = rng.random((gh, gw)) < rng.uniform(0.1, 0.6)
    # Uneven cells, as at the image's right and bottom borders.
    x_edges = np.concatenate(([0.0], np.cumsum(rng.integers(1, 5, gw) * 4.0)))
    y_edges = np.concatenate(([0.0], np.cumsum(rng.integers(1, 5, gh) * 4.0)))
    grid = OccupancyGrid(occupied, x_edges, y_edges)
    for min_w, min_h in ((0.0, 0.0), (8.0, 4.0), (12.0, 12.0)):
        best, rects = brute_force(occupied, x_edges, y_edges, min_w, min_h)
        got = largest_free_rectangle(grid, min_w, min_h)
        if best == 0:
            assert got is None
        else:
            assert got is not None and _area(got) == best and got in rects


def test_ties_go_to_the_rectangle_nearest_the_preferred_point():
    occupied = np.zeros((4, 9), bool)
    occupied[:, 4] = True  # a pole in the middle: two equal free bands
    grid = OccupancyGrid(occupied, np.arange(10) * 10.0, np.arange(5) * 10.0)
    assert largest_free_rectangle(grid, prefer_near=(80, 20)) == (50.0, 0.0, 90.0, 40.0)
    assert largest_free_rectangle(grid, prefer_near=(10, 20)) == (0.0, 0.0, 40.0, 40.0)


def test_required_size_rules_out_small_gaps():
    occupied = np.zeros((5, 10), bool)
    occupied[:, 2] = True
    occupied[:, 6:] = True  # free: columns 0-1 (2 wide) and 3-5 (3 wide)
    grid = OccupancyGrid(occupied, np.arange(11) * 16.0, np.arange(6) * 16.0)
    assert largest_free_rectangle(grid) == (48.0, 0.0, 96.0, 80.0)
    assert largest_free_rectangle(grid, min_width_px=49.0) is None
    assert largest_free_rectangle(grid, min_width_px=48.0, min_height_px=80.0) == (48.0, 0.0, 96.0, 80.0)
    assert largest_free_rectangle(grid, min_height_px=81.0) is None
    assert largest_free_rectangle(OccupancyGrid(np.zeros((0, 0), bool), np.zeros(1), np.zeros(1))) is None


def test_boxes_occupy_the_cells_they_touch():
    cfg = AvoidanceConfig(grid_cell_px=10)
    depth = np.full((40, 60), np.nan)
    grid = occupancy_grid(np.array([[12.0, 0.0, 25.0, 15.0], [59.0, 39.0, 70.0, 50.0], [30, 30, 30, 30]]), depth, cfg)
    want = np.zeros((4, 6), bool)
    want[0:2, 1:3] = True  # x 12-25 touches columns 1 and 2, y 0-15 rows 0 and 1
    want[3, 5] = True  # the corner box, partly outside the image
    np.testing.assert_array_equal(grid.occupied, want)  # the zero-size box occupies nothing
    np.testing.assert_array_equal(grid.x_edges, np.arange(7) * 10.0)


def test_near_depths_occupy_cells_invalid_ones_do_not():
    cfg = AvoidanceConfig(grid_cell_px=16, occupied_depth_m=6.0, occupied_cell_fraction=0.2)
    depth = np.full((32, 64), 20.0)
    depth[:16, :16] = 2.0  # a near wall: occupied
    depth[16:, :16] = np.nan  # unknown: free
    depth[:16, 16:32] = 0.0  # invalid zeros: free
    depth[16:, 16:32] = 20.0
    depth[18, 18] = depth[22, 26] = 1.0  # stray near pixels: 2 of the cell's 16 samples, under 20 %
    depth[:16, 32:48] = 6.0  # exactly at the threshold: occupied
    depth[:, 48:] = 6.01
    depth[18::4, 50] = 1.0  # 4 of 16 samples (rows 18, 22, 26, 30; samples sit at 2 + 4k): 25 %, occupied
    grid = occupancy_grid(np.zeros((0, 4)), depth, cfg)
    want = np.array([[True, False, True, False], [False, False, False, True]])
    np.testing.assert_array_equal(grid.occupied, want)


def naive_occupancy(boxes, depth, cfg, cell):
    """The grid cell by cell: box overlap, then the share of near samples at rows/cols stride//2 + k·stride."""
    h, w = depth.shape
    stride = max(cell // 4, 1)
    gh, gw = -(-h // cell), -(-w // cell)
    out = np.zeros((gh, gw), bool)
    for r in range(gh):
        for c in range(gw):
            y0, y1, x0, x1 = r * cell, min((r + 1) * cell, h), c * cell, min((c + 1) * cell, w)
            samples = [
                depth[y, x]
                for y in range(y0, y1)
                for x in range(x0, x1)
                if y % stride == stride // 2 % stride and x % stride == stride // 2 % stride
            ]
            near = [v for v in samples if cfg.min_valid_depth_m < v <= cfg.occupied_depth_m]
            out[r, c] = bool(samples) and len(near) / len(samples) >= cfg.occupied_cell_fraction
            out[r, c] |= any(b[0] < x1 and b[2] > x0 and b[1] < y1 and b[3] > y0 for b in boxes)
    return out


@pytest.mark.parametrize("shape, cell", [((33, 41), 8), ((48, 64), 16), ((17, 9), 4), ((50, 70), 3)])
def test_occupancy_matches_a_per_cell_loop(shape, cell):
    rng = np.random.default_rng(shape[0])
    depth = rng.uniform(1.0, 12.0, shape)
    depth[rng.random(shape) < 0.2] = np.nan
    depth[rng.random(shape) < 0.05] = -1.0
    boxes = np.array([[2.5, 3.0, 9.0, 11.0], [30.0, 0.0, 45.0, 5.0]])
    cfg = AvoidanceConfig(grid_cell_px=cell, occupied_depth_m=4.0, occupied_cell_fraction=0.3)
    grid = occupancy_grid(boxes, depth, cfg)
    np.testing.assert_array_equal(grid.occupied, naive_occupancy(boxes, depth, cfg, cell))


def test_cells_grow_for_large_images():
    cfg = AvoidanceConfig(grid_cell_px=16, grid_max_cells=64)
    assert grid_cell_size((480, 640), cfg) == 16
    assert grid_cell_size((3000, 4000), cfg) == 63
    grid = occupancy_grid(np.zeros((0, 4)), np.full((3000, 4000), np.nan, np.float32), cfg)
    assert grid.occupied.shape == (48, 64) and grid.x_edges[-1] == 4000 and grid.y_edges[-1] == 3000
    empty = occupancy_grid(np.zeros((0, 4)), np.zeros((0, 0)), cfg)
    assert empty.occupied.shape == (0, 0)
