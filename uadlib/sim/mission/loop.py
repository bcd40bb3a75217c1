"""Simulated mission of Bigazzi et al. 2022 (Section 3, Fig. 12): take-off, a straight leg that
collides with a building, the return leg and landing, flown with the radar + vision ODS of
:mod:`uadlib.mapping` and its climb avoidance in the world of :mod:`uadlib.sim.mission.world`.
``uad-mission --out docs/img/mapping_mission.png`` (:mod:`uadlib.cli.mission`) redraws the plot of
docs/mapping.md.

The obstacle detection runs during the cruise legs; take-off and landing are vertical moves below
a forward-looking ROI, so the detection is off there (the ground under a landing vehicle would
otherwise keep it in the air).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uadlib.mapping.avoidance import ClimbAvoidance, WaypointPlanner
from uadlib.mapping.detection import ObstacleDetectionSystem, SourceDetector, radar_detector, vision_detector
from uadlib.mapping.pose import Pose, body_to_world
from uadlib.mapping.radar import RadarGate, radar_plane_to_world, radar_to_plane
from uadlib.sim.mission.world import BoxObstacle, MappingWorld, RadarSim, StereoCameraSim
from uadlib.stereo.pointcloud import camera_to_body, depth_to_points


@dataclass
class MissionConfig:
    """Scene, flight and detector settings (ROI depths default to the paper's 7 m / 10 m)."""

    building: BoxObstacle = BoxObstacle((-15.0, 40.0, 0.0), (15.0, 55.0, 12.0))
    start_xy: tuple[float, float] = (0.0, 0.0)
    goal_xy: tuple[float, float] = (0.0, 80.0)
    cruise_alt_m: float = 6.0
    cruise_speed_mps: float = 4.0
    climb_speed_mps: float = 2.0
    dt_s: float = 0.1
    tau_s: float = 0.4
    max_time_s: float = 150.0
    use_vision: bool = True
    use_radar: bool = True
    avoidance: bool = True
    vision_depth_m: float = 7.0
    radar_depth_m: float = 10.0
    vision_resolution_m: float = 0.5
    radar_resolution_m: float = 1.0
    fov_deg: float = 24.0
    vision_roi_height_m: float = 2.0
    radar_roi_height_m: float = 2.0
    seed: int = 0
    camera: StereoCameraSim = field(default_factory=StereoCameraSim)
    radar: RadarSim = field(default_factory=RadarSim)
    gate: RadarGate = field(default_factory=RadarGate)


@dataclass
class MissionLog:
    """Per-step record of a run (arrays of length T) and the final maps."""

    time: np.ndarray
    position: np.ndarray
    phase: list[str]
    avoiding: np.ndarray
    triggered_by: list[list[str]]
    in_occupied_voxel: np.ndarray
    collided: bool
    completed: bool
    detectors: dict[str, SourceDetector]


def _detectors(cfg: MissionConfig) -> list[SourceDetector]:
    dets = []
    if cfg.use_vision:
        dets.append(vision_detector(cfg.vision_depth_m, cfg.vision_resolution_m, cfg.fov_deg, cfg.vision_roi_height_m))
    if cfg.use_radar:
        dets.append(radar_detector(cfg.radar_depth_m, cfg.radar_resolution_m, cfg.fov_deg, cfg.radar_roi_height_m))
    return dets


def _attitude(velocity: np.ndarray, yaw: float) -> tuple[float, float]:
    """Roll/pitch of a multirotor flying at ``velocity``: it leans ~1.5 deg per m/s into the motion."""
    fwd = velocity[0] * np.sin(yaw) + velocity[1] * np.cos(yaw)
    right = velocity[0] * np.cos(yaw) - velocity[1] * np.sin(yaw)
    k = np.radians(1.5)
    return k * right, -k * fwd


def _frames(cfg: MissionConfig, world: MappingWorld, pose: Pose, rng: np.random.Generator) -> dict:
    frames = {}
    if cfg.use_vision:
        cam = cfg.camera
        depth = cam.render(world, pose, rng)
        pts_c = depth_to_points(depth, cam.fx, cam.fy, cam.cx, cam.cy, max_depth_m=cam.max_depth_m)
        pts_b = camera_to_body(pts_c, cam.rotation_bc, cam.translation_bc)
        frames["vision"] = (body_to_world(pts_b, pose), None)
    if cfg.use_radar:
        r, az, el = cfg.radar.measure(world, pose, rng)
        frames["radar"] = (radar_plane_to_world(radar_to_plane(r, az, el, cfg.gate), pose), None)
    return frames


def _vehicle_voxel_occupied(ods: ObstacleDetectionSystem, position: np.ndarray) -> bool:
    return any(bool(d.vmap.occupied(position[None, :])[0]) for d in ods.detectors.values())


def run_mission(cfg: MissionConfig | None = None) -> MissionLog:
    """Fly the mission; stops early at a collision with the building."""
    cfg = MissionConfig() if cfg is None else cfg
    rng = np.random.default_rng(cfg.seed)
    world = MappingWorld((cfg.building,))
    planner = WaypointPlanner([cfg.goal_xy, cfg.start_xy], cfg.cruise_alt_m, cfg.cruise_speed_mps)
    avoid = ClimbAvoidance(cfg.climb_speed_mps)
    ods = ObstacleDetectionSystem(_detectors(cfg))
    pos = np.array([*cfg.start_xy, 0.0])
    vel = np.zeros(3)
    log_t, log_p, log_phase, log_avoid, log_src, log_occ = [], [], [], [], [], []
    collided = False
    for step in range(int(round(cfg.max_time_s / cfg.dt_s))):
        v1, yaw = planner.velocity(pos)
        if planner.phase == "done":
            break
        roll, pitch = _attitude(vel, yaw)
        pose = Pose(pos, roll, pitch, yaw)
        sources: list[str] = []
        if planner.phase == "cruise":
            result = ods.step(pos, yaw, _frames(cfg, world, pose, rng))
            sources = result.sources
        v_cmd = avoid.command(v1, bool(sources)) if cfg.avoidance else v1
        log_t.append(step * cfg.dt_s)
        log_p.append(pos.copy())
        log_phase.append(planner.phase)
        log_avoid.append(avoid.active and cfg.avoidance)
        log_src.append(sources)
        # First-order velocity response of the autopilot, then integrate the position.
        vel = vel + (v_cmd - vel) * min(1.0, cfg.dt_s / cfg.tau_s)
        pos = pos + vel * cfg.dt_s
        pos[2] = max(pos[2], 0.0)
        # "Entering" = moving into a voxel that the maps held occupied when the move was commanded.
        log_occ.append(planner.phase == "cruise" and _vehicle_voxel_occupied(ods, pos))
        if world.collides(pos[None, :])[0]:
            collided = True
            log_t.append((step + 1) * cfg.dt_s)
            log_p.append(pos.copy())
            log_phase.append(planner.phase)
            log_avoid.append(False)
            log_src.append([])
            log_occ.append(True)
            break
    return MissionLog(
        time=np.asarray(log_t),
        position=np.asarray(log_p),
        phase=log_phase,
        avoiding=np.asarray(log_avoid, dtype=bool),
        triggered_by=log_src,
        in_occupied_voxel=np.asarray(log_occ, dtype=bool),
        collided=collided,
        completed=planner.phase == "done",
        detectors=ods.detectors,
    )


def mission_variants(seed: int = 0) -> dict[str, MissionConfig]:
    """The four runs compared in docs/mapping.md: both sensors, each sensor alone, no avoidance."""
    return {
        "radar + vision": MissionConfig(seed=seed),
        "vision only (7 m ROI)": MissionConfig(seed=seed, use_radar=False),
        "radar only (10 m ROI)": MissionConfig(seed=seed, use_vision=False),
        "no avoidance": MissionConfig(seed=seed, avoidance=False),
    }


def mission_summary(log: MissionLog, cfg: MissionConfig) -> str:
    """One line: collision, completion, highest altitude, triggering sensors, closest approach."""
    srcs = sorted({s for step in log.triggered_by for s in step})
    return (
        f"collided={log.collided} completed={log.completed} "
        f"max_alt={log.position[:, 2].max():.1f} m triggers={srcs} "
        f"min_dist={cfg.building.distance(log.position).min():.2f} m"
    )
