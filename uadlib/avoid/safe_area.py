"""The safe area of paper 000 (Sec. 3.3.3, Figs. 8 and 10): the largest obstacle-free rectangle of the
image (that the drone fits through, in the planner's "robust" mode).

A coarse occupancy grid marks as occupied every cell that a detection box touches and (unless
``near_depths=False``, the planner's "paper" mode) every cell where enough of the valid depths are
nearer than ``occupied_depth_m`` (undetected obstacles, walls, the ground). The largest empty
axis-aligned rectangle of the grid whose size is at least the required one is found for all (top row,
bottom row, right column) at once: per pair of rows, a column is free when no occupied cell lies
between them, and the run of free columns ending at each column is the widest rectangle with those
rows and that right edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uadlib.avoid.adaptive import as_boxes
from uadlib.avoid.config import AvoidanceConfig

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class OccupancyGrid:
    """``occupied`` (rows, cols) bool over cells bounded by ``x_edges`` (cols + 1,) and ``y_edges``
    (rows + 1,) in pixels."""

    occupied: np.ndarray
    x_edges: np.ndarray
    y_edges: np.ndarray


def grid_cell_size(shape: tuple[int, int], config: AvoidanceConfig) -> int:
    """Cell side in pixels: ``grid_cell_px``, grown so that neither side has more than ``grid_max_cells``."""
    h, w = int(shape[0]), int(shape[1])
    return max(config.grid_cell_px, math.ceil(w / config.grid_max_cells), math.ceil(h / config.grid_max_cells))


def _edges(size: int, cell: int) -> np.ndarray:
    return np.append(np.arange(0, size, cell), size).astype(np.float64)


def occupancy_grid(
    boxes: object, depth: np.ndarray, config: AvoidanceConfig, near_depths: bool = True
) -> OccupancyGrid:
    """The occupancy grid of an image from its detection boxes and depth map (H, W).

    ``near_depths=False`` marks only the cells the boxes touch (the paper's "area where no obstacle is
    detected", Fig. 12); the depth map then gives only the image size.
    """
    h, w = depth.shape
    cell = grid_cell_size((h, w), config)
    x_edges, y_edges = _edges(w, cell), _edges(h, cell)
    gw, gh = len(x_edges) - 1, len(y_edges) - 1
    occupied = np.zeros((gh, gw), bool)
    if gw == 0 or gh == 0:
        return OccupancyGrid(occupied, x_edges, y_edges)
    b = as_boxes(boxes)
    b = b[np.isfinite(b).all(1)]
    if len(b):
        # A box touches a cell when their open intervals overlap on both axes (zero-size boxes touch none).
        x_hit = (b[:, 0:1] < x_edges[None, 1:]) & (b[:, 2:3] > x_edges[None, :-1])
        y_hit = (b[:, 1:2] < y_edges[None, 1:]) & (b[:, 3:4] > y_edges[None, :-1])
        occupied |= (y_hit.T.astype(np.int64) @ x_hit.astype(np.int64)) > 0
    if not near_depths:
        return OccupancyGrid(occupied, x_edges, y_edges)
    # About 4 x 4 depth samples per cell are enough to tell a near surface from stray pixels.
    stride = max(cell // 4, 1)
    ys = np.arange(stride // 2, h, stride)
    xs = np.arange(stride // 2, w, stride)
    samples = depth[stride // 2 :: stride, stride // 2 :: stride]  # a view: rows ys, columns xs
    # NaN and inf fail one of the comparisons: only valid near depths count.
    near = (samples > config.min_valid_depth_m) & (samples <= min(config.occupied_depth_m, config.max_valid_depth_m))
    # Per-cell sums: the samples of cell row r are ys[row_at[r]:row_at[r + 1]] (the same for columns).
    # One zero row and column of padding keep every segment start a valid index for reduceat.
    row_at = np.searchsorted(ys, y_edges)
    col_at = np.searchsorted(xs, x_edges)
    padded = np.zeros((len(ys) + 1, len(xs) + 1), np.int32)
    padded[:-1, :-1] = near
    per_cell = np.add.reduceat(np.add.reduceat(padded, row_at[:-1], axis=0), col_at[:-1], axis=1)
    counts = np.diff(row_at)[:, None] * np.diff(col_at)[None, :]
    # reduceat returns a lone element for an empty segment: those cells have no samples and stay free.
    near_share = np.divide(per_cell, counts, out=np.zeros((gh, gw)), where=counts > 0)
    occupied |= near_share >= config.occupied_cell_fraction
    return OccupancyGrid(occupied, x_edges, y_edges)


def largest_free_rectangle(
    grid: OccupancyGrid,
    min_width_px: float = 0.0,
    min_height_px: float = 0.0,
    prefer_near: tuple[float, float] | None = None,
) -> Box | None:
    """The largest-area rectangle (x1, y1, x2, y2) of free cells at least min_width_px x min_height_px,
    or None when none fits. Ties go to the rectangle whose centre is nearest ``prefer_near``."""
    occ = grid.occupied
    gh, gw = occ.shape
    if gh == 0 or gw == 0:
        return None
    # Row pairs (top t, bottom b) tall enough; per pair, column j is blocked when an occupied cell lies
    # between t and b (from the column-wise cumulative count).
    top, bottom = np.triu_indices(gh)
    height = grid.y_edges[bottom + 1] - grid.y_edges[top]
    tall = height >= min_height_px
    top, bottom, height = top[tall], bottom[tall], height[tall]
    if not len(top):
        return None
    cumulative = np.vstack((np.zeros((1, gw), np.int64), np.cumsum(occ, axis=0, dtype=np.int64)))
    blocked = cumulative[bottom + 1] > cumulative[top]
    col = np.arange(gw)
    last_blocked = np.maximum.accumulate(np.where(blocked, col, -1), axis=1)
    run = col - last_blocked  # free columns ending at j (0 where j is blocked)
    first_col = np.maximum(col - run + 1, 0)
    width = grid.x_edges[col + 1] - grid.x_edges[first_col]
    fits = (run > 0) & (width >= min_width_px)
    area = np.where(fits, width * height[:, None], -1.0)
    best = float(area.max())
    if best <= 0:
        return None
    p, j = np.nonzero(area == best)
    x1, x2 = grid.x_edges[first_col[p, j]], grid.x_edges[j + 1]
    y1, y2 = grid.y_edges[top[p]], grid.y_edges[bottom[p] + 1]
    pick = 0
    if prefer_near is not None and len(p) > 1:
        pick = int(np.argmin(((x1 + x2) / 2 - prefer_near[0]) ** 2 + ((y1 + y2) / 2 - prefer_near[1]) ** 2))
    return float(x1[pick]), float(y1[pick]), float(x2[pick]), float(y2[pick])
