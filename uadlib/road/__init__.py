"""Road hazard avoidance (paper 002), vehicle side; numpy only, no torch.

A kinematic bicycle model (the MPC's prediction model), polyline reference paths, pure pursuit, a
dense interior-point QP solver, a linear time-varying MPC with obstacle constraints, a
constant-velocity obstacle tracker and the local planner (lane and speed decisions plus the
pure-pursuit reference roll-out). Scenarios, the perception stand-in and the closed-loop simulation
are in :mod:`uadlib.sim`; see docs/road.md.
"""

from uadlib.road.bicycle import BicycleParams, KinematicBicycle, derivative, euler_step, jacobians
from uadlib.road.mpc import LTVMPC, MPCConfig, MPCSolution, ObstacleForecast, euler_rollout
from uadlib.road.path import ReferencePath
from uadlib.road.planner import LocalPlanner, Plan, PlannerConfig, RoadConfig
from uadlib.road.pure_pursuit import PurePursuit, PurePursuitConfig
from uadlib.road.qp import QPResult, kkt_residuals, solve_qp
from uadlib.road.tracker import ObstacleDetections, ObstacleTracker, TrackEstimate

__all__ = [
    "BicycleParams",
    "KinematicBicycle",
    "LTVMPC",
    "LocalPlanner",
    "MPCConfig",
    "MPCSolution",
    "ObstacleDetections",
    "ObstacleForecast",
    "ObstacleTracker",
    "Plan",
    "PlannerConfig",
    "PurePursuit",
    "PurePursuitConfig",
    "QPResult",
    "ReferencePath",
    "RoadConfig",
    "TrackEstimate",
    "derivative",
    "euler_rollout",
    "euler_step",
    "jacobians",
    "kkt_residuals",
    "solve_qp",
]
