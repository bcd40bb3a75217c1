"""Perception commands as body-frame velocity and yaw-rate setpoints, clamped to the vehicle's limits.

Axes are MAVLink's body frame: x forward, y right, z DOWN (NED), yaw rate positive clockwise seen
from above (a right turn). So a climb is a negative ``vz``; the avoidance command's Δh (Eq. 14,
<= 0 rises) maps to ``vz`` with its own sign. No pymavlink here: these are plain numbers, and
the type mask bits are MAVLink's ``POSITION_TARGET_TYPEMASK`` values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

# MAV_FRAME values (MAVLink common.xml)
FRAMES = {"local_ned": 1, "local_offset_ned": 7, "body_ned": 8, "body_offset_ned": 9}

# POSITION_TARGET_TYPEMASK bits: a set bit tells the autopilot to ignore that field
IGNORE_X, IGNORE_Y, IGNORE_Z = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AX, IGNORE_AY, IGNORE_AZ = 64, 128, 256
IGNORE_YAW, IGNORE_YAW_RATE = 1024, 2048
# velocity and yaw rate used; position, acceleration and yaw ignored (= 1479)
VELOCITY_YAW_RATE_MASK = IGNORE_X | IGNORE_Y | IGNORE_Z | IGNORE_AX | IGNORE_AY | IGNORE_AZ | IGNORE_YAW

# the fields shared with DroneLimits
_LIMIT_FIELDS = ("cruise_speed_mps", "slow_speed_mps", "avoid_speed_mps", "max_climb_rate_mps", "max_yaw_rate_rad_s")


@dataclass(frozen=True)
class VehicleLimits:
    """Speeds (m/s) and rates the setpoints use and never exceed.

    The defaults are those of :class:`uadlib.sim.flight.loop.DroneLimits`; :meth:`from_drone_limits`
    takes any object with its field names (so the simulated drone and the real one share one set).

    Attributes:
        cruise_speed_mps, slow_speed_mps, avoid_speed_mps: forward speed of ``continue``, ``slow`` and
            an ``avoid`` leg.
        max_speed_mps: bound on the horizontal speed of any setpoint (None: the largest of the three).
        max_climb_rate_mps: bound on |vz|.
        max_yaw_rate_rad_s: bound on |yaw rate|; also the turn rate of ``hover_rotate``.
    """

    cruise_speed_mps: float = 2.0
    slow_speed_mps: float = 1.0
    avoid_speed_mps: float = 1.0
    max_speed_mps: float | None = None
    max_climb_rate_mps: float = 1.0
    max_yaw_rate_rad_s: float = math.radians(60.0)

    def __post_init__(self) -> None:
        for name in _LIMIT_FIELDS:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"VehicleLimits.{name} must be finite and > 0, got {value}")
        if self.max_speed_mps is not None and not (math.isfinite(self.max_speed_mps) and self.max_speed_mps > 0):
            raise ValueError(f"VehicleLimits.max_speed_mps must be finite and > 0 or None, got {self.max_speed_mps}")

    @property
    def speed_bound(self) -> float:
        if self.max_speed_mps is not None:
            return self.max_speed_mps
        return max(self.cruise_speed_mps, self.slow_speed_mps, self.avoid_speed_mps)

    @classmethod
    def from_drone_limits(cls, limits: Any, max_speed_mps: float | None = None) -> VehicleLimits:
        """The limits of a ``DroneLimits`` (or any object with its speed and rate fields)."""
        return cls(**{n: float(getattr(limits, n)) for n in _LIMIT_FIELDS}, max_speed_mps=max_speed_mps)


@dataclass(frozen=True)
class Setpoint:
    """A body-frame velocity (m/s; x forward, y right, z down) and yaw rate (rad/s, positive right)."""

    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    yaw_rate: float = 0.0
    source: str = "hover"  # what it was made from, for records and messages

    @property
    def is_hover(self) -> bool:
        return self.vx == self.vy == self.vz == self.yaw_rate == 0.0


HOVER = Setpoint(source="hover")


def _finite(value: float) -> float:
    return float(value) if math.isfinite(value) else 0.0


def clamp(setpoint: Setpoint, limits: VehicleLimits) -> Setpoint:
    """Horizontal speed scaled down to the bound (direction kept); |vz| and |yaw rate| clipped."""
    vx, vy = _finite(setpoint.vx), _finite(setpoint.vy)
    speed = math.hypot(vx, vy)
    if speed > limits.speed_bound:
        vx, vy = vx * limits.speed_bound / speed, vy * limits.speed_bound / speed
    vz = max(-limits.max_climb_rate_mps, min(limits.max_climb_rate_mps, _finite(setpoint.vz)))
    r = limits.max_yaw_rate_rad_s
    yaw_rate = max(-r, min(r, _finite(setpoint.yaw_rate)))
    return Setpoint(vx, vy, vz, yaw_rate, setpoint.source)


def from_avoid_command(
    command: Any, limits: VehicleLimits, min_leg_s: float = 1.0, rotate_direction: float = 1.0
) -> Setpoint:
    """The setpoint of an avoidance :class:`~uadlib.avoid.Command` (Algorithm 1).

    - ``continue`` / ``slow``: straight ahead at the cruise / slow speed.
    - ``avoid``: the leg to the safe area (Δβ, Δh, e of Eqs. 13-15) flown as velocities over the leg's
      duration ``T = max(e / avoid speed, min_leg_s)``: forward ``e / T``, yaw rate ``Δβ / T``,
      ``vz = Δh / T`` (Δh <= 0 rises, and NED's z points down, so the sign carries over), then clamped.
    - ``hover_rotate``: no translation, turning at the yaw-rate bound (``rotate_direction`` +1: right).
    """
    action = command.action
    if action == "continue":
        return clamp(Setpoint(limits.cruise_speed_mps, source=action), limits)
    if action == "slow":
        return clamp(Setpoint(limits.slow_speed_mps, source=action), limits)
    if action == "hover_rotate":
        return Setpoint(yaw_rate=math.copysign(limits.max_yaw_rate_rad_s, rotate_direction), source=action)
    if action != "avoid":
        raise ValueError(f"unknown avoidance action {action!r}")
    forward = max(_finite(command.forward_m), 0.0)
    duration = max(forward / limits.avoid_speed_mps, min_leg_s)
    sp = Setpoint(
        forward / duration, 0.0, _finite(command.height_change_m) / duration, _finite(command.yaw_change_rad) / duration
    )
    return clamp(Setpoint(sp.vx, sp.vy, sp.vz, sp.yaw_rate, action), limits)


def from_servo_command(command: Any, limits: VehicleLimits) -> Setpoint:
    """The setpoint of the pursuit servo's :class:`~uadlib.track.servo.Command` (camera axes: ``vx`` right,
    ``vy`` down, ``vz`` forward) for a forward-looking camera: body x = camera z, y = camera x, z = camera y."""
    sp = Setpoint(_finite(command.vz), _finite(command.vx), _finite(command.vy), _finite(command.yaw_rate))
    return clamp(Setpoint(sp.vx, sp.vy, sp.vz, sp.yaw_rate, f"servo:{command.action}"), limits)


def to_setpoint(command: Any, limits: VehicleLimits, **avoid_options: float) -> Setpoint:
    """A :class:`Setpoint` (clamped), an avoidance command or a servo command, as a clamped setpoint."""
    if isinstance(command, Setpoint):
        return clamp(command, limits)
    if hasattr(command, "height_change_m") and hasattr(command, "yaw_change_rad"):
        return from_avoid_command(command, limits, **avoid_options)
    if all(hasattr(command, n) for n in ("vx", "vy", "vz", "yaw_rate")):
        return from_servo_command(command, limits)
    raise TypeError(
        f"cannot send a {type(command).__name__}: expected uadlib.avoid.Command, uadlib.track.servo.Command or Setpoint"
    )
