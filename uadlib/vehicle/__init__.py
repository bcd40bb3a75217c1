"""The link to a real vehicle: perception commands as MAVLink velocity setpoints, with heartbeat and failsafes.

:class:`MavlinkVehicle` (pymavlink, the ``[mavlink]`` extra) sends avoidance and pursuit commands
as ``SET_POSITION_TARGET_LOCAL_NED`` body-frame velocity and yaw-rate setpoints; the conversion
(:mod:`uadlib.vehicle.setpoints`) needs no pymavlink. Deployment side: no torch. See docs/vehicle.md.
"""

from uadlib.vehicle.mavlink import MavlinkUnavailable, MavlinkVehicle
from uadlib.vehicle.setpoints import Setpoint, VehicleLimits, clamp

__all__ = [
    "MavlinkUnavailable",
    "MavlinkVehicle",
    "Setpoint",
    "VehicleLimits",
    "clamp",
]
