"""Voxel occupancy maps, the cylindrical-sector ROI and the radar + vision obstacle detection system
of Bigazzi et al. 2022 (*Fast Obstacle Detection System for UAS Based on Complementary Use of Radar
and Stereoscopic Camera*). numpy only; see docs/mapping.md."""

from uadlib.mapping.avoidance import ClimbAvoidance, WaypointPlanner
from uadlib.mapping.detection import (
    ObstacleDetectionSystem,
    OdsResult,
    SourceDetector,
    radar_detector,
    vision_detector,
)
from uadlib.mapping.key_index import KeyIndex
from uadlib.mapping.pose import Pose, body_to_world, yaw_body_to_world
from uadlib.mapping.radar import RadarGate, cartesian_to_radar, radar_plane_to_world, radar_to_plane
from uadlib.mapping.roi import RegionOfInterest, RoiHit, first_occupied, roi_points, roi_to_world, roi_volume_estimate
from uadlib.mapping.voxel_map import OccupancyModel, VoxelMap

__all__ = [
    "ClimbAvoidance",
    "KeyIndex",
    "ObstacleDetectionSystem",
    "OccupancyModel",
    "OdsResult",
    "Pose",
    "RadarGate",
    "RegionOfInterest",
    "RoiHit",
    "SourceDetector",
    "VoxelMap",
    "WaypointPlanner",
    "body_to_world",
    "cartesian_to_radar",
    "first_occupied",
    "radar_detector",
    "radar_plane_to_world",
    "radar_to_plane",
    "roi_points",
    "roi_to_world",
    "roi_volume_estimate",
    "vision_detector",
    "yaw_body_to_world",
]
