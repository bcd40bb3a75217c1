"""The link to a real vehicle: perception commands as MAVLink velocity setpoints, with heartbeat and failsafes.

:class:`MavlinkVehicle` (pymavlink, the ``[mavlink]`` extra) sends avoidance and pursuit commands
as ``SET_POSITION_TARGET_LOCAL_NED`` body-frame velocity and yaw-rate setpoints; the conversion
(:mod:`uadlib.vehicle.setpoints`) needs no pymavlink. Deployment side: no torch. See docs/vehicle.md.
"""

from uadlib.vehicle.mavlink import MavlinkUnavailable, MavlinkVehicle, load_mavutil
from uadlib.vehicle.setpoints import (
    FRAMES,
    HOVER,
    VELOCITY_YAW_RATE_MASK,
    Setpoint,
    VehicleLimits,
    clamp,
    from_avoid_command,
    from_servo_command,
    to_setpoint,
)

__all__ = [
    "FRAMES",
    "HOVER",
    "VELOCITY_YAW_RATE_MASK",
    "MavlinkUnavailable",
    "MavlinkVehicle",
    "Setpoint",
    "VehicleLimits",
    "clamp",
    "from_avoid_command",
    "from_servo_command",
    "load_mavutil",
    "to_setpoint",
]
