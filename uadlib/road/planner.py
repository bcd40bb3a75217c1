"""Local planning for road hazard avoidance: lane and speed decisions, and a pure-pursuit reference.

Paper 002 uses Pure Pursuit for local planning and MPC for tracking. The planner here decides, from the
tracked obstacles, which lane to drive in (keep to the first lane, change lanes around a slower or
stopped vehicle when the neighbouring lane is clear, otherwise follow) and at what speed (the cruise
speed, lowered by a gap-keeping law behind a leader), then rolls the bicycle model forward under
pure-pursuit steering towards the chosen lane's centre line and a speed-tracking acceleration. That
roll-out is kinematically feasible and smooth; it is the reference (states and inputs) the MPC tracks
while enforcing the obstacle constraints itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uadlib.road.bicycle import BicycleParams, euler_step
from uadlib.road.path import ReferencePath
from uadlib.road.pure_pursuit import PurePursuit, PurePursuitConfig
from uadlib.road.tracker import TrackEstimate


@dataclass(frozen=True)
class RoadConfig:
    """A straight road along +x with ``n_lanes`` lanes; lane i is centred at y = i·lane_width."""

    n_lanes: int = 2
    lane_width: float = 3.5
    length: float = 2000.0

    def lane_centre(self, lane: int) -> float:
        return lane * self.lane_width

    def lane_of(self, y: np.ndarray | float) -> np.ndarray:
        return np.clip(np.round(np.asarray(y) / self.lane_width), 0, self.n_lanes - 1).astype(int)

    @property
    def bounds(self) -> tuple[float, float]:
        """(y_min, y_max) of the paved surface."""
        return (-self.lane_width / 2, (self.n_lanes - 0.5) * self.lane_width)


@dataclass(frozen=True)
class PlannerConfig:
    """Decision thresholds (SI units).

    Attributes:
        cruise_speed: the set speed.
        time_headway, standstill_gap: desired bumper gap s0 + T·v behind a leader.
        closing_time: time constant of the gap-keeping speed law inside the desired gap.
        comfort_brake: deceleration (m/s²) of the braking curve that approaches a leader.
        trigger_time: a slower leader closer than s0 + trigger_time·v triggers a lane change.
        lane_change_time: assumed duration of a lane change, for the front gap acceptance.
        rear_time: how long a faster car behind may close in on us in the new lane (rear gap acceptance).
        hold_time: minimum time between lane decisions (hysteresis).
        return_time: moving back towards lane 0 needs it clear for s0 + return_time·v.
        accel_gain, comfort_accel: speed tracking of the reference roll-out.
        obstacle_half_length, obstacle_half_width: the size assumed for a detected vehicle (a car).
    """

    cruise_speed: float = 50 / 3.6
    time_headway: float = 1.5
    standstill_gap: float = 6.0
    closing_time: float = 5.0
    comfort_brake: float = 2.0
    trigger_time: float = 4.5
    lane_change_time: float = 4.0
    rear_time: float = 8.0
    hold_time: float = 2.0
    return_time: float = 8.0
    accel_gain: float = 0.8
    comfort_accel: tuple[float, float] = (-4.0, 1.5)
    obstacle_half_length: float = 2.3
    obstacle_half_width: float = 0.925


@dataclass(frozen=True)
class Plan:
    reference: np.ndarray  # (N+1, 4)
    reference_inputs: np.ndarray  # (N, 2)
    target_lane: int
    target_speed: float


class LocalPlanner:
    """Lane and speed decisions plus the pure-pursuit reference roll-out."""

    def __init__(
        self,
        road: RoadConfig,
        params: BicycleParams,
        config: PlannerConfig,
        horizon: int,
        dt: float,
        pursuit: PurePursuitConfig | None = None,
    ) -> None:
        self.road, self.params, self.config = road, params, config
        self.horizon, self.dt = horizon, dt
        self.pursuit = PurePursuit(params, pursuit or PurePursuitConfig(base=6.0, gain=1.4, max_lookahead=45.0))
        # A straight lane is one segment: projections and look-ahead searches stay O(1).
        self.lanes = [
            ReferencePath.straight((-100.0, road.lane_centre(i)), 0.0, road.length, spacing=road.length)
            for i in range(road.n_lanes)
        ]
        self.target_lane: int | None = None
        self.waiting_for: int | None = None
        self._last_decision = -np.inf

    def _gaps(self, ego: np.ndarray, tracks: list[TrackEstimate], lane: int) -> tuple[np.ndarray, np.ndarray]:
        """Bumper gaps and speeds of the tracks in ``lane``; the gap is >= 0 for cars whose centre is
        ahead of ours and <= 0 (-0.0 when alongside) for the others."""
        if not tracks:
            return np.zeros(0), np.zeros(0)
        pos = np.array([t.position for t in tracks])
        vel = np.array([t.velocity for t in tracks])
        in_lane = self._in_lane(tracks, lane)
        centre_x = ego[0] + self.params.centre_offset
        dx = pos[in_lane, 0] - centre_x
        reach = self.params.length / 2 + self.config.obstacle_half_length
        gap = np.maximum(np.abs(dx) - reach, 0.0)
        return np.where(dx > 0, gap, -gap), vel[in_lane, 0]

    def _in_lane(self, tracks: list[TrackEstimate], lane: int) -> np.ndarray:
        pos = np.array([t.position for t in tracks]).reshape(-1, 2)
        return np.abs(pos[:, 1] - self.road.lane_centre(lane)) < self.road.lane_width / 2

    def _sigma_x(self, tracks: list[TrackEstimate], lane: int) -> np.ndarray:
        """Longitudinal position standard deviation of the tracks in ``lane`` (order of :meth:`_gaps`)."""
        if not tracks:
            return np.zeros(0)
        var = np.array([t.covariance[0, 0] for t in tracks])
        return np.sqrt(np.maximum(var[self._in_lane(tracks, lane)], 0.0))

    def _leader(self, ego: np.ndarray, tracks: list[TrackEstimate], lane: int) -> tuple[float, float]:
        """(gap, speed) of the nearest vehicle ahead in ``lane``; (inf, inf) when the lane is free."""
        gap, speed = self._gaps(ego, tracks, lane)
        ahead = ~np.signbit(gap)
        if not np.any(ahead):
            return np.inf, np.inf
        i = np.argmin(np.where(ahead, gap, np.inf))
        return float(gap[i]), float(speed[i])

    def _safe(self, ego: np.ndarray, tracks: list[TrackEstimate], lane: int, scale: float = 1.0) -> bool:
        """Gap acceptance: nobody alongside, nobody ahead we would close on within a lane change,
        nobody behind who would close on us. ``scale`` < 1 relaxes the required gaps (abort test)."""
        c, v = self.config, float(ego[3])
        gap, speed = self._gaps(ego, tracks, lane)
        behind = np.signbit(gap)
        ahead = ~behind
        # Two standard deviations of each track's position: a car predicted through the blind spot
        # (out of the camera's view) grows uncertain and needs a wider gap.
        margin = 2.0 * self._sigma_x(tracks, lane)
        need_front = scale * (c.standstill_gap + np.maximum(v - speed, 0.0) * c.lane_change_time) + margin
        # A faster car behind keeps closing while we are in its lane, not only during the change.
        need_rear = scale * (c.standstill_gap + np.maximum(speed - v, 0.0) * c.rear_time) + margin
        ok_front = np.all(gap[ahead] > need_front[ahead])
        ok_rear = np.all(-gap[behind] > need_rear[behind])
        return bool(ok_front and ok_rear)

    def _reach(self, horizon: float | None) -> float:
        """Look-ahead distance s0 + horizon·v_cruise of the lane decisions.

        It uses the set speed, not the current one: thresholds that shrank while the car slows down
        would make a lane look clear, then blocked again once the car has sped up.
        """
        c = self.config
        return c.standstill_gap + (c.trigger_time if horizon is None else horizon) * c.cruise_speed

    def _obstructed(
        self, ego: np.ndarray, tracks: list[TrackEstimate], lane: int, horizon: float | None = None
    ) -> bool:
        """A slower leader within :meth:`_reach` (``trigger_time`` by default)."""
        gap, speed = self._leader(ego, tracks, lane)
        return gap < self._reach(horizon) and speed < self.config.cruise_speed - 1.0

    def _prospect(self, ego: np.ndarray, tracks: list[TrackEstimate], lane: int, horizon: float) -> tuple[float, float]:
        """(speed the lane allows soon, leader gap): the leader's speed if it is within reach,
        otherwise the cruise speed."""
        c = self.config
        gap, speed = self._leader(ego, tracks, lane)
        return (min(c.cruise_speed, speed) if gap < self._reach(horizon) else c.cruise_speed), gap

    def _better(self, ego: np.ndarray, tracks: list[TrackEstimate], lane: int, than: int) -> bool:
        """Whether ``lane`` lets the car go faster (or, as fast, further) than lane ``than``; a lane
        nearer lane 0 is judged over the longer ``return_time`` so the car does not weave."""
        c = self.config
        horizon = c.return_time if lane < than else c.trigger_time
        v_new, gap_new = self._prospect(ego, tracks, lane, horizon)
        v_old, gap_old = self._prospect(ego, tracks, than, c.trigger_time)
        if v_new > v_old + 1.0:
            return True
        return v_new > v_old - 1.0 and gap_new > gap_old + c.standstill_gap

    def decide_lane(self, ego: np.ndarray, tracks: list[TrackEstimate], t: float) -> int:
        """Keep to lane 0; leave an obstructed lane for a clear, better neighbour; return when clear."""
        current = int(self.road.lane_of(ego[1] + self.params.centre_offset * np.sin(ego[2])))
        if self.target_lane is None:
            self.target_lane = current
        target = self.target_lane
        if t - self._last_decision < self.config.hold_time:
            # Abort a lane change that became clearly unsafe while the car is still mostly in its old
            # lane; "clearly" (half the gaps) keeps measurement noise at the threshold from flip-flopping.
            if target != current and not self._safe(ego, tracks, target, scale=0.5):
                self.target_lane, self._last_decision = current, t
            return self.target_lane
        choice = target
        self.waiting_for = None
        if self._obstructed(ego, tracks, target):
            better = [
                ln
                for ln in (target - 1, target + 1)
                if 0 <= ln < self.road.n_lanes and self._better(ego, tracks, ln, target)
            ]
            options = [ln for ln in better if self._safe(ego, tracks, ln)]
            if options:
                choice = min(options)
            elif better:
                # The better lane is blocked for now: match its traffic to merge into the next gap.
                self.waiting_for = min(better)
        elif (
            target > 0
            and not self._obstructed(ego, tracks, target - 1, self.config.return_time)
            and self._safe(ego, tracks, target - 1)
        ):
            # Going back needs a longer clear stretch than staying: no weaving in and out.
            choice = target - 1
        if choice != target:
            self.target_lane, self._last_decision = choice, t
        return self.target_lane

    def _follow_speed(self, gap: float, speed: float) -> float:
        """Speed from which a constant ``comfort_brake`` deceleration reaches the leader's speed exactly
        at the desired gap s0 + T·v_l: v = sqrt(v_l² + 2·b·(gap - s0 - T·v_l)), and v_l once inside it."""
        c = self.config
        speed = max(speed, 0.0)
        excess = gap - c.standstill_gap - c.time_headway * speed
        if excess <= 0:
            # Too close: fall back further at the rate the gap error asks for.
            return max(speed + excess / c.closing_time, 0.0)
        return float(np.sqrt(speed**2 + 2.0 * c.comfort_brake * excess))

    def target_speed(self, ego: np.ndarray, tracks: list[TrackEstimate], lane: int) -> float:
        """Cruise speed, lowered to keep the gap s0 + T·v_l behind the target lane's leader (and behind
        the leader of the lane the car waits to merge into).

        While the car is still moving out of its old lane the vehicle it leaves behind is not in this
        law: the MPC's obstacle constraint slows or steers the car around it as needed.
        """
        v = self.config.cruise_speed
        gap, speed = self._leader(ego, tracks, lane)
        if np.isfinite(gap):
            v = min(v, self._follow_speed(gap, speed))
        if self.waiting_for is not None:
            # Matching the speed of a slower car in the lane we wait for shrinks the front gap it needs
            # (need_front) to the standstill gap, so the car can merge in right behind it.
            gap, speed = self._leader(ego, tracks, self.waiting_for)
            if np.isfinite(gap) and speed < float(ego[3]):
                v = min(v, max(speed, 0.0))
        return float(v)

    def plan(self, ego: np.ndarray, tracks: list[TrackEstimate], t: float) -> Plan:
        lane = self.decide_lane(ego, tracks, t)
        v_target = self.target_speed(ego, tracks, lane)
        ref, inputs = self.rollout(ego, lane, v_target)
        return Plan(ref, inputs, lane, v_target)

    def rollout(self, ego: np.ndarray, lane: int, v_target: float) -> tuple[np.ndarray, np.ndarray]:
        """Pure-pursuit and speed-tracking roll-out of the Euler model the MPC predicts with."""
        c, p = self.config, self.params
        ref = np.empty((self.horizon + 1, 4))
        inputs = np.empty((self.horizon, 2))
        ref[0] = ego
        path = self.lanes[lane]
        for k in range(self.horizon):
            delta, _ = self.pursuit.steer(ref[k], path)
            lim = float(p.steer_limit(ref[k, 3]))
            delta = float(np.clip(delta, -lim, lim))
            a = float(np.clip(c.accel_gain * (v_target - ref[k, 3]), *c.comfort_accel))
            inputs[k] = (a, delta)
            ref[k + 1] = euler_step(ref[k], inputs[k], self.dt, p.wheelbase)
            ref[k + 1, 3] = max(ref[k + 1, 3], 0.0)
        return ref, inputs
