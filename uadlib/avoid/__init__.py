"""Visual obstacle avoidance of paper 000 (UAD-YOLOv8, Sec. 3.3): adaptive distance detection
(Algorithm 2), the centre region and safe area, and the action commands (Algorithm 1, Eqs. 11-15).

Deployment side: numpy only (OpenCV reaches it through ``uadlib.stereo``'s depth maps). See
docs/avoid.md.
"""

from uadlib.avoid.adaptive import (
    SamplePoints,
    adaptive_distance,
    adaptive_distances,
    as_boxes,
    as_depth_map,
    circle_means,
    circle_radii,
    filter_outliers,
    sample_points,
    valid_depths,
)
from uadlib.avoid.camera import PinholeCamera
from uadlib.avoid.command import Command
from uadlib.avoid.config import ACTIONS, MODES, AvoidanceConfig
from uadlib.avoid.kinds import ObstacleKinds
from uadlib.avoid.manoeuvre import Manoeuvre, manoeuvre
from uadlib.avoid.planner import AvoidancePlanner, centre_action, obstacle_action
from uadlib.avoid.regions import centre_depth, centre_region, overlap_ratios, region_area
from uadlib.avoid.safe_area import OccupancyGrid, grid_cell_size, largest_free_rectangle, occupancy_grid

__all__ = [
    "ACTIONS",
    "MODES",
    "AvoidanceConfig",
    "AvoidancePlanner",
    "Command",
    "Manoeuvre",
    "ObstacleKinds",
    "OccupancyGrid",
    "PinholeCamera",
    "SamplePoints",
    "adaptive_distance",
    "adaptive_distances",
    "as_boxes",
    "as_depth_map",
    "centre_action",
    "centre_depth",
    "centre_region",
    "circle_means",
    "circle_radii",
    "filter_outliers",
    "grid_cell_size",
    "largest_free_rectangle",
    "manoeuvre",
    "obstacle_action",
    "occupancy_grid",
    "overlap_ratios",
    "region_area",
    "sample_points",
    "valid_depths",
]
