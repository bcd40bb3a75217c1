"""Road hazard scenarios of paper 002's simulation: a host car cruising at 50 or 70 km/h meets a
stopped vehicle in its lane and slower moving vehicles in both lanes.

The paper (CarSim/PreScan) does not publish its scenario geometry; these scenarios are built to the
same description: static and moving obstacle vehicles on a two-lane road, the moving vehicles faster
in the 70 km/h case ("the threshold for the speed of moving vehicles ... was increased"), and the car
has to follow, slow down and change lanes to get through.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uadlib.road.planner import RoadConfig


@dataclass(frozen=True)
class ObstacleVehicle:
    """An obstacle car driving straight along its lane at constant speed (0 = parked)."""

    x0: float
    lane: int
    speed: float
    length: float = 4.6
    width: float = 1.85

    def centres(self, t: np.ndarray, road: RoadConfig) -> np.ndarray:
        """Centres (..., 2) at times t."""
        t = np.asarray(t, np.float64)
        return np.stack([self.x0 + self.speed * t, np.full(t.shape, road.lane_centre(self.lane))], axis=-1)


@dataclass(frozen=True)
class RoadScenario:
    name: str
    cruise_speed: float
    duration: float
    obstacles: tuple[ObstacleVehicle, ...]
    road: RoadConfig = RoadConfig()
    start_lane: int = 0

    def obstacle_centres(self, t: float | np.ndarray) -> np.ndarray:
        """(len(t), n_obstacles, 2) true centres."""
        t = np.atleast_1d(np.asarray(t, np.float64))
        return np.stack([ob.centres(t, self.road) for ob in self.obstacles], axis=1)


def paper_road_scenario(speed_kmh: float = 50.0, duration: float | None = None) -> RoadScenario:
    """Host at ``speed_kmh`` in lane 0 (origin at its rear axle, t = 0) on a two-lane road.

    - a stopped car in lane 0, ten seconds ahead at the cruise speed;
    - a slower car (0.8 of the cruise speed) in lane 1, level with the gap the host needs to get
      around the stopped car: the host slows down, merges in behind it and follows it past;
    - a slow car (half the cruise speed) in lane 0 further on, overtaken through lane 1.

    Only vehicles ahead matter because the host senses with a forward stereo camera. Positions and
    speeds scale with the cruise speed, so both speeds meet the same situations and the moving cars
    are faster in the 70 km/h case (56 and 35 km/h against 40 and 25 km/h).
    """
    v = speed_kmh / 3.6
    obstacles = (
        ObstacleVehicle(x0=10.0 * v, lane=0, speed=0.0),
        ObstacleVehicle(x0=2.5 * v, lane=1, speed=0.8 * v),
        ObstacleVehicle(x0=16.0 * v, lane=0, speed=0.5 * v),
    )
    return RoadScenario(
        name=f"{speed_kmh:g} km/h",
        cruise_speed=v,
        duration=duration if duration is not None else 40.0,
        obstacles=obstacles,
    )
