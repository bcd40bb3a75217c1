"""Every threshold and size of paper 000's avoidance (Sec. 3.3, Algorithms 1 and 2) in one frozen
dataclass; docs/avoid.md explains each default."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from uadlib.avoid.kinds import ObstacleKinds

ACTIONS = ("continue", "slow", "avoid", "hover_rotate")
# "robust": Algorithm 1 with the safety rules of docs/avoid.md (the default, the one that flies best);
# "paper": Algorithm 1 exactly as the pseudo-code of paper 000 writes it.
MODES = ("robust", "paper")

# Detector class names that mean one of the kinds (lower case). Names not listed here and not a kind
# themselves, e.g. the single class "obstacle" of a merged-class model, range as ``default_kind``.
_CLASS_KINDS = {
    "pedestrian": "person",
    "people": "person",
    "vehicle": "car",
    "truck": "car",
    "bus": "car",
    "van": "car",
}


def _positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"AvoidanceConfig.{name} must be finite and > 0, got {value}")


@dataclass(frozen=True)
class AvoidanceConfig:
    """Thresholds and sizes of Algorithms 1 and 2, the centre region and the safe-area search.

    Decision (Algorithm 1, Fig. 9a):
        mode: "robust" (default): Algorithm 1 with the library's safety rules: the centre depth D is
            consulted on every frame and the more urgent decision wins, an overlapping obstacle without
            a distance is at least "slow", no valid depth gives ``blind_action``, and the safe area must
            fit the drone and avoid near depths. "paper": Algorithm 1 exactly as written: a frame with
            any detection decides by the detections alone, "continue" wherever the pseudo-code says so;
            D only without any detection (docs/avoid.md lists every difference).
        overlap_threshold: an obstacle decides when its box covers more than this share S of the
            centre region (the paper's 10 %).
        slow_distance_m, avoid_distance_m, hover_distance_m: the bands 10 / 6 / 3 m; d in (6, 10] slows,
            (3, 6] avoids through the safe area, <= 3 hovers and rotates, > 10 continues.
        blind_action: "robust" mode's action when no obstacle is ranged and the centre region has no
            valid depth (never "continue"): "hover_rotate" (default) or "slow".
    Centre region (Sec. 3.3.3):
        centre_square_m, centre_distance_m: the square (1 m) projected from this far ahead (3 m).
        drone_width_m, drone_height_m: the drone's size; the square grows by it on each axis.
        centre_blocked_fraction: D is the depth at which this share of the corridor ahead (the centre
            region's cross-section carried along the axis) is covered by valid depths.
        centre_corridor: beyond ``centre_distance_m`` only points inside that corridor count (False:
            every point of the region counts, the plain nearest-rank percentile).
        centre_min_valid_fraction: fewer valid samples than this share of the region leaves D invalid.
        centre_samples_per_side: the region is sampled on a grid of at most this many pixels per side.
    Ranging (Algorithm 2):
        kinds: the sampling circles per kind.
        class_kinds: detector class name (case-insensitive) -> kind, for names that are not kinds.
        default_kind: the kind of any other name (unknown classes, a single-class "obstacle" model).
        min_valid_depth_m, max_valid_depth_m: depths outside (min, max] are invalid samples, as are
            NaN and inf.
        outlier_mad_k: a circle keeps samples within k scaled MADs (1.4826·MAD) of its median.
        outlier_floor_fraction: the tolerance is never below this share of the median.
        min_valid_samples: a circle with fewer valid samples (of its 17) is left out of the mean.
    Safe area (Sec. 3.3.3, Fig. 10):
        grid_cell_px: side of an occupancy cell in pixels.
        grid_max_cells: the cells grow so that neither grid side exceeds this many cells.
        occupied_depth_m: a valid depth at or below this is an obstacle in the occupancy grid ("robust"
            mode; in "paper" mode only detection boxes occupy it).
        occupied_cell_fraction: a cell is occupied when this share of its samples is that near.
    """

    overlap_threshold: float = 0.10
    slow_distance_m: float = 10.0
    avoid_distance_m: float = 6.0
    hover_distance_m: float = 3.0
    mode: str = "robust"
    blind_action: str = "hover_rotate"
    centre_square_m: float = 1.0
    centre_distance_m: float = 3.0
    drone_width_m: float = 0.5
    drone_height_m: float = 0.2
    centre_blocked_fraction: float = 0.10
    centre_corridor: bool = True
    centre_min_valid_fraction: float = 0.05
    centre_samples_per_side: int = 48
    kinds: ObstacleKinds = field(default_factory=ObstacleKinds)
    class_kinds: Mapping[str, str] = field(default_factory=lambda: dict(_CLASS_KINDS))
    default_kind: str = "pole"
    min_valid_depth_m: float = 0.1
    max_valid_depth_m: float = 100.0
    outlier_mad_k: float = 3.0
    outlier_floor_fraction: float = 0.01
    min_valid_samples: int = 5
    grid_cell_px: int = 16
    grid_max_cells: int = 64
    occupied_depth_m: float = 6.0
    occupied_cell_fraction: float = 0.2

    def __post_init__(self) -> None:
        if not 0 <= self.overlap_threshold < 1:
            raise ValueError(f"AvoidanceConfig.overlap_threshold must be in [0, 1), got {self.overlap_threshold}")
        for name in ("hover_distance_m", "centre_square_m", "centre_distance_m", "max_valid_depth_m"):
            _positive(name, getattr(self, name))
        if not (self.hover_distance_m < self.avoid_distance_m < self.slow_distance_m < np.inf):
            raise ValueError(
                "AvoidanceConfig needs hover_distance_m < avoid_distance_m < slow_distance_m (finite), got "
                f"{self.hover_distance_m}, {self.avoid_distance_m}, {self.slow_distance_m}"
            )
        if self.mode not in MODES:
            raise ValueError(f"AvoidanceConfig.mode must be one of {MODES}, got {self.mode!r}")
        if self.blind_action not in ("slow", "hover_rotate"):
            raise ValueError(
                f"AvoidanceConfig.blind_action must be 'slow' or 'hover_rotate', got {self.blind_action!r}"
            )
        for name in ("drone_width_m", "drone_height_m", "min_valid_depth_m", "outlier_floor_fraction"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"AvoidanceConfig.{name} must be finite and >= 0, got {value}")
        if self.min_valid_depth_m >= self.max_valid_depth_m:
            raise ValueError(
                f"AvoidanceConfig needs min_valid_depth_m < max_valid_depth_m, got "
                f"{self.min_valid_depth_m}, {self.max_valid_depth_m}"
            )
        for name in ("centre_blocked_fraction", "centre_min_valid_fraction", "occupied_cell_fraction"):
            if not 0 < getattr(self, name) <= 1:
                raise ValueError(f"AvoidanceConfig.{name} must be in (0, 1], got {getattr(self, name)}")
        _positive("outlier_mad_k", self.outlier_mad_k)
        _positive("occupied_depth_m", self.occupied_depth_m)
        for name in ("centre_samples_per_side", "min_valid_samples", "grid_cell_px", "grid_max_cells"):
            value = getattr(self, name)
            if not (isinstance(value, int | np.integer) and value >= 1):
                raise ValueError(f"AvoidanceConfig.{name} must be an integer >= 1, got {value!r}")
        if not isinstance(self.kinds, ObstacleKinds):
            raise ValueError(f"AvoidanceConfig.kinds must be an ObstacleKinds, got {type(self.kinds).__name__}")
        class_kinds = {str(name).strip().lower(): kind for name, kind in self.class_kinds.items()}
        known = set(self.kinds.names)
        bad = sorted(f"{name!r} -> {kind!r}" for name, kind in class_kinds.items() if kind not in known)
        if bad:
            raise ValueError(f"AvoidanceConfig.class_kinds maps to kinds not in kinds.names {sorted(known)}: {bad}")
        if self.default_kind not in known:
            raise ValueError(f"AvoidanceConfig.default_kind {self.default_kind!r} is not one of {sorted(known)}")
        object.__setattr__(self, "class_kinds", MappingProxyType(class_kinds))

    def __hash__(self) -> int:
        values = [getattr(self, f) for f in self.__dataclass_fields__ if f != "class_kinds"]
        return hash((*values, tuple(sorted(self.class_kinds.items()))))

    def kind_of(self, name: str) -> str:
        """The kind a detector class name ranges as: itself if it is a kind, its ``class_kinds`` entry,
        else ``default_kind``."""
        key = str(name).strip().lower()
        if key in self.kinds.relative_radii:
            return key
        return self.class_kinds.get(key, self.default_kind)

    @property
    def centre_size_m(self) -> tuple[float, float]:
        """(width, height) in metres of the centre region at ``centre_distance_m``: the square grown by
        the drone's size."""
        return self.centre_square_m + self.drone_width_m, self.centre_square_m + self.drone_height_m
