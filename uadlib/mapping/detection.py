"""The obstacle detection system (ODS) of Bigazzi et al. 2022 (Sections 2.5-2.6).

Two independent detectors, each with its own map and ROI:

* vision: a *local* map at 0.5 m rebuilt from every stereo frame (the SLAM pose drifts, so only the
  current frame is trusted), ROI depth 7 m in the paper's flights;
* radar: a *global* map at 1 m kept for the whole mission (weak reflectors show up only now and
  then, so every target ever seen is kept), targets inflated because the sensor is coarse, ROI
  depth 10 m in the paper's flights.

The system triggers when either detector finds an occupied voxel (probability > 0.5) in its ROI.
A detector that fails on bad input is reported and skipped; the other keeps working.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from uadlib.mapping.roi import RegionOfInterest, RoiHit
from uadlib.mapping.voxel_map import OccupancyModel, VoxelMap


@dataclass
class SourceDetector:
    """One sensor's map plus its ROI. ``persistent=False`` is a local map, ``True`` a global one."""

    name: str
    vmap: VoxelMap
    roi: RegionOfInterest
    persistent: bool
    threshold: float = 0.5
    inflate_xy_m: float = 0.0
    inflate_z_m: float = 0.0

    def __post_init__(self) -> None:
        if abs(self.roi.resolution_m - self.vmap.resolution) > 1e-12:
            raise ValueError(
                f"detector {self.name!r}: ROI resolution {self.roi.resolution_m} m differs from the map's "
                f"{self.vmap.resolution} m; sample the ROI at the map resolution (Appendix A)"
            )

    def update(self, points_w: np.ndarray | None, origin: np.ndarray | None = None) -> None:
        """Integrate one frame of world points (``None``: no frame, the map stays as it is)."""
        if points_w is None:
            return
        if not self.persistent:
            self.vmap.clear()
        self.vmap.insert_points(points_w, origin=origin, inflate_xy_m=self.inflate_xy_m, inflate_z_m=self.inflate_z_m)

    def check(self, position: np.ndarray, yaw: float) -> RoiHit:
        return self.roi.query(self.vmap, position, yaw, self.threshold)


def vision_detector(
    depth_m: float = 7.0,
    resolution_m: float = 0.5,
    fov_deg: float = 24.0,
    height_m: float = 0.5,
    model: OccupancyModel | None = None,
) -> SourceDetector:
    """Vision detector with the paper's settings: local map at 0.5 m, ROI 7 m deep."""
    return SourceDetector(
        "vision",
        VoxelMap(resolution_m, model),
        RegionOfInterest(depth_m, resolution_m, fov_deg, height_m),
        persistent=False,
    )


def radar_detector(
    depth_m: float = 10.0,
    resolution_m: float = 1.0,
    fov_deg: float = 24.0,
    height_m: float = 1.0,
    inflate_xy_m: float = 1.0,
    inflate_z_m: float = 0.0,
    model: OccupancyModel | None = None,
) -> SourceDetector:
    """Radar detector with the paper's settings: global map at 1 m, ROI 10 m deep, inflated targets."""
    return SourceDetector(
        "radar",
        VoxelMap(resolution_m, model),
        RegionOfInterest(depth_m, resolution_m, fov_deg, height_m),
        persistent=True,
        inflate_xy_m=inflate_xy_m,
        inflate_z_m=inflate_z_m,
    )


@dataclass
class OdsResult:
    """Per-detector ROI hits, the detectors that failed this frame, and the combined trigger."""

    hits: dict[str, RoiHit] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)

    @property
    def triggered(self) -> bool:
        return any(h.occupied for h in self.hits.values())

    @property
    def sources(self) -> list[str]:
        return [name for name, h in self.hits.items() if h.occupied]


class ObstacleDetectionSystem:
    """Runs independent :class:`SourceDetector` s and ORs their verdicts (the paper's ODS node)."""

    def __init__(self, detectors: Sequence[SourceDetector]) -> None:
        names = [d.name for d in detectors]
        if len(set(names)) != len(names):
            raise ValueError(f"detector names must be unique, got {names}")
        self.detectors = {d.name: d for d in detectors}

    def step(
        self,
        position: np.ndarray,
        yaw: float,
        frames: dict[str, tuple[np.ndarray, np.ndarray | None] | None],
    ) -> OdsResult:
        """Update every detector with its frame ``(points_w, sensor_origin)`` and query its ROI.

        ``frames`` maps detector names to this step's data; a missing name or ``None`` means no
        new frame for that sensor.
        """
        unknown = set(frames) - set(self.detectors)
        if unknown:
            raise ValueError(f"frames for unknown detectors {sorted(unknown)}; known: {sorted(self.detectors)}")
        result = OdsResult()
        for name, det in self.detectors.items():
            frame = frames.get(name)
            try:
                if frame is not None:
                    det.update(frame[0], frame[1])
                result.hits[name] = det.check(position, yaw)
            except ValueError as exc:  # one sensor's bad data must not blind the other one
                result.errors[name] = str(exc)
        return result
