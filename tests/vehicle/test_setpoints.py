"""Perception commands as body-frame setpoints: values, signs and limits (no pymavlink needed)."""

from __future__ import annotations

import math
import sys

import pytest

from uadlib.avoid.command import Command as AvoidCommand
from uadlib.sim.flight.loop import DroneLimits
from uadlib.track.servo import Command as ServoCommand
from uadlib.vehicle import MavlinkUnavailable, MavlinkVehicle, Setpoint, VehicleLimits
from uadlib.vehicle.setpoints import FRAMES, VELOCITY_YAW_RATE_MASK, from_avoid_command, to_setpoint

LIMITS = VehicleLimits(cruise_speed_mps=3.0, slow_speed_mps=1.5, avoid_speed_mps=1.0, max_climb_rate_mps=0.8)


def test_the_type_mask_uses_velocity_and_yaw_rate_only():
    used = {8: "vx", 16: "vy", 32: "vz", 2048: "yaw_rate"}
    ignored = {1, 2, 4, 64, 128, 256, 1024}  # x, y, z, ax, ay, az, yaw
    assert VELOCITY_YAW_RATE_MASK == sum(ignored)
    assert all(not VELOCITY_YAW_RATE_MASK & bit for bit in used)
    assert not VELOCITY_YAW_RATE_MASK & 512  # not a force setpoint
    assert FRAMES["body_ned"] == 8 and FRAMES["body_offset_ned"] == 9


def test_limits_follow_the_simulated_drone():
    drone = DroneLimits(cruise_speed_mps=4.0, max_yaw_rate_rad_s=0.7, max_climb_rate_mps=0.5)
    limits = VehicleLimits.from_drone_limits(drone)
    assert (limits.cruise_speed_mps, limits.max_yaw_rate_rad_s, limits.max_climb_rate_mps) == (4.0, 0.7, 0.5)
    assert limits.speed_bound == 4.0
    defaults = VehicleLimits.from_drone_limits(DroneLimits())
    assert defaults == VehicleLimits()


def test_continue_and_slow_fly_straight_ahead():
    assert to_setpoint(AvoidCommand("continue"), LIMITS) == Setpoint(3.0, 0.0, 0.0, 0.0, "continue")
    assert to_setpoint(AvoidCommand("slow"), LIMITS) == Setpoint(1.5, 0.0, 0.0, 0.0, "slow")


def test_an_avoid_leg_becomes_velocities_over_its_duration():
    # e = 4 m at 1 m/s: T = 4 s; Δβ = 0.4 rad right -> 0.1 rad/s; Δh = -2 m (rise) -> vz = -0.5 m/s (up in NED)
    sp = to_setpoint(AvoidCommand("avoid", yaw_change_rad=0.4, height_change_m=-2.0, forward_m=4.0), LIMITS)
    assert (sp.vx, sp.vy, sp.vz, sp.yaw_rate) == pytest.approx((1.0, 0.0, -0.5, 0.1))
    # a descent (Δh > 0) is a positive vz, a left turn a negative yaw rate; a short leg takes min_leg_s
    sp = from_avoid_command(AvoidCommand("avoid", -0.3, 0.2, 0.5), LIMITS, min_leg_s=1.0)
    assert (sp.vx, sp.vz, sp.yaw_rate) == pytest.approx((0.5, 0.2, -0.3))


def test_limits_clamp_every_axis():
    sp = to_setpoint(AvoidCommand("avoid", yaw_change_rad=30.0, height_change_m=-40.0, forward_m=1.0), LIMITS)
    assert sp.vz == pytest.approx(-0.8) and sp.yaw_rate == pytest.approx(LIMITS.max_yaw_rate_rad_s)
    fast = to_setpoint(Setpoint(6.0, 8.0, 0.0, 0.0), LIMITS)  # 10 m/s scaled to the 3 m/s bound, direction kept
    assert (fast.vx, fast.vy) == pytest.approx((1.8, 2.4))
    assert to_setpoint(Setpoint(math.nan, 0.0, math.inf, 0.0), LIMITS).is_hover


def test_hover_rotate_turns_in_place_at_the_rate_bound():
    sp = to_setpoint(AvoidCommand("hover_rotate"), LIMITS)
    assert (sp.vx, sp.vy, sp.vz) == (0.0, 0.0, 0.0) and sp.yaw_rate == pytest.approx(math.radians(60))
    left = from_avoid_command(AvoidCommand("hover_rotate"), LIMITS, rotate_direction=-1)
    assert left.yaw_rate == pytest.approx(-math.radians(60))


def test_servo_camera_axes_map_to_the_body_frame():
    # camera: vx right, vy down, vz forward -> body: x forward, y right, z down
    sp = to_setpoint(ServoCommand("forward+right", vx=0.4, vy=-0.3, vz=1.2, yaw_rate=0.2), LIMITS)
    assert (sp.vx, sp.vy, sp.vz, sp.yaw_rate) == pytest.approx((1.2, 0.4, -0.3, 0.2))
    assert sp.source == "servo:forward+right"
    assert to_setpoint(ServoCommand("hover"), LIMITS).is_hover


def test_other_objects_are_refused():
    with pytest.raises(TypeError, match="cannot send a dict"):
        to_setpoint({"action": "continue"}, LIMITS)


def test_without_pymavlink_one_line_names_the_extra(monkeypatch):
    for name in ("pymavlink", "pymavlink.mavutil"):  # None in sys.modules: the import fails, loaded or not
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(MavlinkUnavailable, match=r"uadlib\[mavlink\]") as err:
        MavlinkVehicle("udpout:127.0.0.1:9")
    assert "\n" not in str(err.value)


def test_a_heartbeat_below_one_hertz_is_refused():
    with pytest.raises(ValueError, match="heartbeat_hz must be >= 1"):
        MavlinkVehicle("udpout:127.0.0.1:9", heartbeat_hz=0.5)
