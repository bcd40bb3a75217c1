"""Closed-loop avoidance flight of paper 000 (Sec. 3.3): render -> perceive -> Algorithm 1 -> fly.

Every control step (``dt_s``, 0.2 s: the 5 frames/s budget) the forward stereo camera at the drone's
pose is rendered (:mod:`uadlib.worlds.obstacles`), the perception (:mod:`uadlib.sim.flight.perception`)
turns the frame into detections and a depth map, :class:`uadlib.avoid.AvoidancePlanner` issues a
:class:`~uadlib.avoid.Command`, and :class:`CommandExecutor` turns it into motion of a kinematic drone
(position, altitude, yaw) with bounded speed, yaw rate and climb rate. The flight ends at the goal
(the preset path's end is passed), at a collision (the drone's body sphere touches an obstacle or the
ground) or at the step limit (stuck).

How each command flies (the paper gives the commands, not their execution; docs/flight.md gives the
reasons):

- ``continue``: cruise speed, steering back to the preset path by pure pursuit of the path point
  ``lookahead_m`` ahead, the heading kept within ``max_return_angle_rad`` of the path's; altitude back
  to the path's.
- ``slow``: the same at the slow speed.
- ``avoid``: a leg to the safe area's centre: the yaw target is the current yaw plus Δβ (Eq. 13), the
  altitude target the current altitude minus Δh (Eq. 14, Δh <= 0 rises; clamped to the altitude
  range), flown at the slow speed for e metres (Eq. 15), yaw and altitude moving towards their targets
  at the bounded rates. The planner runs every step: a new ``avoid`` replaces the leg; ``continue`` or
  ``slow`` during a leg keep its heading (the drone finishes the sidestep before turning back towards
  the path, which would point it at the obstacle it is passing).
- ``hover_rotate``: stop and turn in place at the yaw-rate bound, towards the half of the view with
  more free depth, until the planner returns ``continue`` or ``avoid``; after a full turn without one,
  ``slow`` is accepted too. The drone then holds the heading it found for ``escape_m`` metres before
  returning to the path.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uadlib.avoid.command import Command
from uadlib.avoid.config import ACTIONS, AvoidanceConfig
from uadlib.avoid.planner import AvoidancePlanner
from uadlib.sim.flight.course import Course, PresetPath
from uadlib.sim.flight.perception import FlightPerception
from uadlib.worlds.obstacles import Obstacle, Pose, StereoFrame, StereoRig, render_geometry, render_stereo


@dataclass(frozen=True)
class DroneLimits:
    """The kinematic drone: speeds (m/s), rates (rad/s, m/s), altitude range (m) and body radius (m)."""

    cruise_speed_mps: float = 2.0
    slow_speed_mps: float = 1.0
    avoid_speed_mps: float = 1.0
    max_yaw_rate_rad_s: float = math.radians(60.0)
    max_climb_rate_mps: float = 1.0
    min_altitude_m: float = 1.0
    max_altitude_m: float = 5.0
    body_radius_m: float = 0.3

    def __post_init__(self) -> None:
        for name in (
            "cruise_speed_mps",
            "slow_speed_mps",
            "avoid_speed_mps",
            "max_yaw_rate_rad_s",
            "max_climb_rate_mps",
            "body_radius_m",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"DroneLimits.{name} must be finite and > 0, got {value}")
        if not 0 < self.min_altitude_m < self.max_altitude_m:
            raise ValueError(
                "DroneLimits needs 0 < min_altitude_m < max_altitude_m, "
                f"got {self.min_altitude_m}, {self.max_altitude_m}"
            )


@dataclass(frozen=True)
class FlightConfig:
    """The closed loop.

    Attributes:
        rig: the forward stereo camera (its left camera is the planner's).
        dt_s: control step (one frame per step).
        limits: the drone.
        lookahead_m: pure-pursuit look-ahead along the preset path.
        max_return_angle_rad: largest heading offset from the path while returning to it.
        escape_m: distance flown on the heading a hover-and-rotate found, before returning to the path.
        max_steps: step limit (None: enough for three times the path at cruise speed, plus 100).
        render_images: shade the frames (None: only when the perception looks at pixels); without
            shading the frames carry 0 x 0 images and only depth, instance map and boxes.
        noise_sigma: the rendered images' sensor noise, grey levels.
        seed: seeds the sensor noise and the perception's random draws.
    """

    rig: StereoRig = field(default_factory=StereoRig)
    dt_s: float = 0.2
    limits: DroneLimits = field(default_factory=DroneLimits)
    lookahead_m: float = 6.0
    max_return_angle_rad: float = math.radians(35.0)
    escape_m: float = 3.0
    max_steps: int | None = None
    render_images: bool | None = None
    noise_sigma: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("dt_s", "lookahead_m", "max_return_angle_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"FlightConfig.{name} must be finite and > 0, got {value}")
        if not (np.isfinite(self.escape_m) and self.escape_m >= 0):
            raise ValueError(f"FlightConfig.escape_m must be finite and >= 0, got {self.escape_m}")
        if self.max_steps is not None and self.max_steps < 1:
            raise ValueError(f"FlightConfig.max_steps must be >= 1 or None, got {self.max_steps}")

    def step_limit(self, path: PresetPath) -> int:
        if self.max_steps is not None:
            return int(self.max_steps)
        return int(math.ceil(3 * path.length / (self.limits.cruise_speed_mps * self.dt_s))) + 100


@dataclass(frozen=True)
class DroneState:
    """Ground position (x, z), altitude and yaw (0 along +Z, positive towards +X), SI units."""

    x: float
    z: float
    altitude: float
    yaw: float

    def pose(self) -> Pose:
        """The camera's pose (level: a gimbal keeps the camera's pitch and roll at zero)."""
        return Pose(x=self.x, z=self.z, altitude=self.altitude, yaw=self.yaw)

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.z, self.altitude, self.yaw])


def wrap_angle(a: float | np.ndarray) -> Any:
    """Angles wrapped to [-π, π)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def step_towards(value: float, target: float, max_change: float) -> float:
    """``value`` moved towards ``target`` by at most ``max_change``."""
    return value + float(np.clip(target - value, -max_change, max_change))


def move(
    state: DroneState, target_yaw: float, target_altitude: float, speed: float, dt: float, limits: DroneLimits
) -> DroneState:
    """One step of the kinematic drone: yaw and altitude towards their targets at the bounded rates
    (the altitude clamped to its range), then forward at ``speed`` along the step's mean heading."""
    turn = float(
        np.clip(wrap_angle(target_yaw - state.yaw), -limits.max_yaw_rate_rad_s * dt, limits.max_yaw_rate_rad_s * dt)
    )
    yaw = state.yaw + turn
    target_altitude = float(np.clip(target_altitude, limits.min_altitude_m, limits.max_altitude_m))
    altitude = step_towards(state.altitude, target_altitude, limits.max_climb_rate_mps * dt)
    altitude = float(np.clip(altitude, limits.min_altitude_m, limits.max_altitude_m))
    heading = state.yaw + turn / 2
    dist = speed * dt
    return DroneState(
        state.x + dist * math.sin(heading), state.z + dist * math.cos(heading), altitude, float(wrap_angle(yaw))
    )


def pursuit_yaw(state: DroneState, path: PresetPath, lookahead_m: float, max_offset_rad: float) -> float:
    """Heading towards the path point ``lookahead_m`` ahead of the drone's projection, within
    ``max_offset_rad`` of the path's heading."""
    along, _ = path.project(np.array([state.x, state.z]))
    target = path.point_at(float(along) + lookahead_m)
    bearing = math.atan2(target[0] - state.x, target[1] - state.z)
    offset = float(np.clip(wrap_angle(bearing - path.yaw), -max_offset_rad, max_offset_rad))
    return path.yaw + offset


def free_side(depth: np.ndarray, far_m: float = 20.0) -> int:
    """+1 when the right half of the view has more free depth than the left, -1 when the left has, 0 on a tie.

    Free depth: the mean of depths capped at ``far_m`` (sky, inf, counts as far; NaN, no measurement,
    is left out).
    """
    d = np.asarray(depth, np.float64)
    capped = np.where(np.isposinf(d), far_m, np.minimum(d, far_m))
    w = d.shape[1]
    means = []
    for half in (capped[:, : w // 2], capped[:, w - w // 2 :]):
        good = half[np.isfinite(half)]
        means.append(float(good.mean()) if good.size else 0.0)
    return int(np.sign(means[1] - means[0]))


@dataclass
class CommandExecutor:
    """Turns Algorithm 1's commands into motion, one step at a time (the state machine of the module doc)."""

    path: PresetPath
    config: FlightConfig
    mode: str = "path"
    leg_yaw: float = 0.0
    leg_altitude: float = 0.0
    leg_left_m: float = 0.0
    hover_direction: int = 1
    hover_turned_rad: float = 0.0

    def step(self, state: DroneState, command: Command, depth: np.ndarray | None = None) -> DroneState:
        cfg, lim, dt = self.config, self.config.limits, self.config.dt_s
        action = command.action
        if action == "hover_rotate":
            if self.mode != "hover":
                self._start_hover(state, depth)
            turn = self.hover_direction * lim.max_yaw_rate_rad_s * dt
            self.hover_turned_rad += abs(turn)
            return move(state, state.yaw + turn, state.altitude, 0.0, dt, lim)
        if self.mode == "hover":
            accepted = ("continue", "avoid") if self.hover_turned_rad < 2 * np.pi else ("continue", "avoid", "slow")
            if action not in accepted:  # not clear yet: keep turning
                turn = self.hover_direction * lim.max_yaw_rate_rad_s * dt
                self.hover_turned_rad += abs(turn)
                return move(state, state.yaw + turn, state.altitude, 0.0, dt, lim)
            # Clear: hold the heading found for escape_m (an avoid below replaces this leg).
            self.mode, self.leg_left_m = "escape", cfg.escape_m
            self.leg_yaw, self.leg_altitude = state.yaw, state.altitude
        if action == "avoid":
            self.mode = "leg"
            self.leg_yaw = state.yaw + command.yaw_change_rad
            self.leg_altitude = float(
                np.clip(state.altitude - command.height_change_m, lim.min_altitude_m, lim.max_altitude_m)
            )
            self.leg_left_m = max(float(command.forward_m), 0.0)
        speed = {"continue": lim.cruise_speed_mps, "slow": lim.slow_speed_mps, "avoid": lim.avoid_speed_mps}[action]
        if self.mode in ("leg", "escape"):
            new = move(state, self.leg_yaw, self.leg_altitude, speed, dt, lim)
            self.leg_left_m -= speed * dt
            if self.leg_left_m <= 1e-9:  # the leg is flown: back to the path from the next step
                self.mode = "path"
            return new
        target = pursuit_yaw(state, self.path, cfg.lookahead_m, cfg.max_return_angle_rad)
        return move(state, target, self.path.altitude, speed, dt, lim)

    def _start_hover(self, state: DroneState, depth: np.ndarray | None) -> None:
        side = free_side(depth) if depth is not None and depth.size else 0
        if side == 0:  # no preference in the view: turn towards the path (right when on it)
            _, lateral = self.path.project(np.array([state.x, state.z]))
            side = -1 if lateral > 0 else 1
        self.mode, self.hover_direction, self.hover_turned_rad = "hover", side, 0.0


def render_frame(
    obstacles: Sequence[Obstacle], rig: StereoRig, pose: Pose, seed: int, images: bool, noise_sigma: float
) -> StereoFrame:
    """The frame at ``pose``: shaded (:func:`~uadlib.worlds.obstacles.render_stereo`) or geometry only
    (depth, instance map and boxes exactly as the shaded frame has them; empty images), 5-10x cheaper."""
    if images:
        return render_stereo(obstacles, rig, pose, seed=seed, noise_sigma=noise_sigma)
    return render_geometry(obstacles, rig, pose)


def body_clearance(obstacles: Sequence[Obstacle], points: np.ndarray) -> np.ndarray:
    """Distance (N,) from world points (N, 3) (x, altitude, z) to the nearest obstacle surface (inf if none)."""
    if not obstacles:
        return np.full(len(points), np.inf)
    return np.min([ob.clearance(points) for ob in obstacles], axis=0)


def segment_points(a: DroneState, b: DroneState, spacing: float) -> np.ndarray:
    """World points (N, 3) at most ``spacing`` metres apart along the straight move from a to b, ends included."""
    pa = np.array([a.x, a.altitude, a.z])
    pb = np.array([b.x, b.altitude, b.z])
    n = max(int(math.ceil(np.linalg.norm(pb - pa) / spacing)), 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return pa + t * (pb - pa)


OnStep = Callable[[int, StereoFrame, list, np.ndarray, Command, DroneState], None]
Decide = Callable[[StereoFrame], Any]  # -> an object with .detections, .depth, .command


@dataclass
class FlightResult:
    """One flight. ``states`` (T + 1, 4) is x, z, altitude, yaw before each of the T steps and at the end;
    ``commands`` and ``modes`` (executor mode after the decision) are per step; ``clearance`` (T,) is the
    smallest distance between the drone's body surface and an obstacle during each step's move."""

    course: Course
    perception: str
    dt_s: float
    body_radius_m: float
    states: np.ndarray
    commands: list[Command]
    modes: list[str]
    clearance: np.ndarray
    outcome: str

    @property
    def actions(self) -> list[str]:
        return [c.action for c in self.commands]

    @property
    def steps(self) -> int:
        return len(self.commands)

    @property
    def collided(self) -> bool:
        return self.outcome == "collision"

    @property
    def reached_goal(self) -> bool:
        return self.outcome == "goal"

    def metrics(self) -> dict[str, Any]:
        return flight_metrics(self.states, self.course.path, self.clearance, self.actions, self.outcome, self.dt_s)

    def summary(self) -> dict[str, Any]:
        """JSON-ready: the course seed and family, the perception, the metrics."""
        m = self.metrics()
        course = {"seed": self.course.seed, "family": self.course.family, "has_wall": self.course.has_wall}
        return {**course, "perception": self.perception, **m}


def flight_metrics(
    states: np.ndarray,
    path: PresetPath,
    clearance: np.ndarray,
    actions: Sequence[str],
    outcome: str,
    dt_s: float,
) -> dict[str, Any]:
    """Metrics of a flight (docs/flight.md defines them).

    completion: farthest progress along the path / path length, clipped to [0, 1]; flown_m: length of
    the 3-D trajectory; detour: flown_m / (completion · path length) (NaN with no progress);
    max_lateral_m: largest |offset| from the path line; goal_offset_m: |offset| where the goal line was
    crossed (NaN unless the outcome is "goal"); min_clearance_m: smallest body-surface to
    obstacle distance (inf without obstacles); commands: count per action; steps and time_s.
    """
    s = np.asarray(states, np.float64).reshape(-1, 4)
    along, lateral = path.project(s[:, :2])
    completion = float(np.clip(along.max() / path.length, 0.0, 1.0))
    xyz = s[:, [0, 2, 1]]
    flown = float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())
    progressed = completion * path.length
    counts = Counter(actions)
    return {
        "outcome": outcome,
        "collided": outcome == "collision",
        "completion": completion,
        "min_clearance_m": float(np.min(clearance)) if len(clearance) else math.inf,
        "flown_m": flown,
        "detour": flown / progressed if progressed > 0 else math.nan,
        "max_lateral_m": float(np.abs(lateral).max()),
        "goal_offset_m": float(abs(lateral[-1])) if outcome == "goal" else math.nan,
        "commands": {a: int(counts.get(a, 0)) for a in ACTIONS},
        "steps": len(actions),
        "time_s": len(actions) * dt_s,
    }


def drone_planner_config(limits: DroneLimits) -> AvoidanceConfig:
    """Algorithm 1's defaults with the centre region grown by this drone's size (its body sphere's
    diameter on both axes), so that the region holds what the drone sweeps."""
    size = 2 * limits.body_radius_m
    return AvoidanceConfig(drone_width_m=size, drone_height_m=size)


def simulate_flight(
    course: Course,
    perception: FlightPerception | None = None,
    config: FlightConfig | None = None,
    planner_config: AvoidanceConfig | None = None,
    on_step: OnStep | None = None,
    decide: Decide | None = None,
) -> FlightResult:
    """Fly ``course`` from the start of its preset path, at its altitude, along its heading.

    Args:
        perception: detector + depth (default: ground-truth boxes and the exact depth).
        config: the loop and the drone (default ``FlightConfig()``: 640 x 480 rig, 0.2 s steps).
        planner_config: Algorithm 1's thresholds (default :func:`drone_planner_config`: the paper's,
            with this drone's size).
        on_step: called every step as ``on_step(step, frame, detections, depth, command, state)`` with
            the state the frame was rendered from, before the drone moves.
        decide: the whole per-frame decision instead of ``perception`` and the planner: called with each
            shaded frame, it returns an object with ``detections``, ``depth`` and ``command`` (e.g. the
            vehicle's :class:`uadlib.avoid.pipeline.AvoidancePipeline` run on ``frame.left``,
            ``frame.right``); ``perception`` and ``planner_config`` are then unused.
    """
    cfg = config or FlightConfig()
    perception = perception or FlightPerception()
    path = course.path
    lim = cfg.limits
    planner = AvoidancePlanner(cfg.rig, planner_config or drone_planner_config(lim))
    executor = CommandExecutor(path, cfg)
    rng = np.random.default_rng([cfg.seed, abs(course.seed)])
    images = (decide is not None or perception.needs_images) if cfg.render_images is None else cfg.render_images
    if decide is not None and not images:
        raise ValueError("simulate_flight: decide looks at the images; FlightConfig.render_images must not be False")
    state = DroneState(path.start[0], path.start[1], path.altitude, path.yaw)
    states, commands, modes, clearance = [state.as_array()], [], [], []
    outcome = "stuck"
    for step in range(cfg.step_limit(path)):
        frame = render_frame(course.obstacles, cfg.rig, state.pose(), int(rng.integers(2**31)), images, cfg.noise_sigma)
        if decide is not None:
            decision = decide(frame)
            detections, depth, command = list(decision.detections), decision.depth, decision.command
        else:
            detections, depth = perception(frame, cfg.rig, rng)
            command = planner.step(detections, depth)
        if on_step is not None:
            on_step(step, frame, detections, depth, command, state)
        new = executor.step(state, command, depth)
        pts = segment_points(state, new, lim.body_radius_m / 2)
        gap = body_clearance(course.obstacles, pts) - lim.body_radius_m
        commands.append(command)
        modes.append(executor.mode)
        clearance.append(float(gap.min()))
        states.append(new.as_array())
        state = new
        if gap.min() <= 0 or pts[:, 1].min() <= lim.body_radius_m:
            outcome = "collision"
            break
        along, _ = path.project(np.array([state.x, state.z]))
        if along >= path.length:
            outcome = "goal"
            break
    return FlightResult(
        course=course,
        perception=perception.label if decide is None else "the vehicle pipeline",
        dt_s=cfg.dt_s,
        body_radius_m=lim.body_radius_m,
        states=np.array(states),
        commands=commands,
        modes=modes,
        clearance=np.array(clearance),
        outcome=outcome,
    )
