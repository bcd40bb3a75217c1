"""MavlinkVehicle against a MAVLink peer on 127.0.0.1: pymavlink plays the vehicle inside the test.

The peer listens (``udpin``), the library connects (``udpout``); the peer answers with an autopilot
HEARTBEAT while ``beating`` is set and records every message with its arrival time. Waits are bounded.
"""

from __future__ import annotations

import math
import socket
import threading
import time

import pytest

from uadlib.avoid.command import Command as AvoidCommand
from uadlib.track.servo import Command as ServoCommand
from uadlib.vehicle import MavlinkVehicle, VehicleLimits

mavutil = pytest.importorskip("pymavlink.mavutil", reason="pymavlink is not installed (pip install pymavlink)")
mavlink = mavutil.mavlink
SETPOINT = "SET_POSITION_TARGET_LOCAL_NED"
LIMITS = VehicleLimits(cruise_speed_mps=2.5, slow_speed_mps=1.2, avoid_speed_mps=1.0, max_climb_rate_mps=1.0)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Peer:
    """The vehicle: system 1, component 1, a PX4 quadrotor heartbeat at 10 Hz while ``beating`` is set."""

    def __init__(self, port: int):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1)
        self.messages: list[tuple[float, object]] = []
        self.beating = threading.Event()
        self.beating.set()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        next_beat = 0.0
        while not self._stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.02)
            if msg is not None and msg.get_type() != "BAD_DATA":
                with self._lock:
                    self.messages.append((time.monotonic(), msg))
            if self.beating.is_set() and time.monotonic() >= next_beat:
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0)
                next_beat = time.monotonic() + 0.1

    def of_type(self, kind: str, since: float = 0.0) -> list[tuple[float, object]]:
        with self._lock:
            return [(t, m) for t, m in self.messages if m.get_type() == kind and t >= since]

    def wait_setpoint(self, predicate, since: float, timeout: float = 3.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for _, msg in self.of_type(SETPOINT, since):
                if predicate(msg):
                    return msg
            time.sleep(0.01)
        return None

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.conn.close()


class Lines(list):
    def __call__(self, line: str) -> None:
        self.append(line)

    def wait_for(self, text: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in self):
                return True
            time.sleep(0.01)
        return False


@pytest.fixture
def link():
    port = free_udp_port()
    peer = Peer(port)
    lines = Lines()
    made: list[MavlinkVehicle] = []

    def connect(**options) -> MavlinkVehicle:
        options = {"limits": LIMITS, "on_event": lines, **options}
        vehicle = MavlinkVehicle(f"udpout:127.0.0.1:{port}", **options)
        made.append(vehicle)
        assert vehicle.wait_link(timeout=5), lines
        return vehicle

    yield peer, connect, lines
    for vehicle in made:
        vehicle.close()
    peer.close()


def _values(msg) -> tuple[float, float, float, float]:
    return (msg.vx, msg.vy, msg.vz, msg.yaw_rate)


def _near(msg, expected, tol=1e-5) -> bool:
    return all(abs(a - b) <= tol for a, b in zip(_values(msg), expected))


def test_heartbeat_identifies_an_onboard_controller_at_the_asked_rate(link):
    peer, connect, _ = link
    vehicle = connect(heartbeat_hz=5.0)
    start = time.monotonic()
    time.sleep(1.0)
    beats = peer.of_type("HEARTBEAT", start)
    assert 4 <= len(beats) <= 7
    msg = beats[0][1]
    assert msg.get_msgId() == mavlink.MAVLINK_MSG_ID_HEARTBEAT
    assert (msg.type, msg.autopilot) == (mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID)
    assert msg.get_srcComponent() == mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
    assert vehicle.target_system == 1 and vehicle.vehicle_autopilot == mavlink.MAV_AUTOPILOT_PX4


@pytest.mark.slow
def test_default_heartbeat_is_at_least_one_hertz(link):
    peer, connect, _ = link
    connect()
    start = time.monotonic()
    time.sleep(2.2)
    times = [t for t, _ in peer.of_type("HEARTBEAT", start)]
    assert len(times) >= 2 and max(b - a for a, b in zip(times, times[1:])) <= 1.15


@pytest.mark.parametrize(
    ("command", "expected"),
    [
        (AvoidCommand("continue"), (2.5, 0.0, 0.0, 0.0)),
        (AvoidCommand("slow"), (1.2, 0.0, 0.0, 0.0)),
        # e = 3 m at 1 m/s: 3 s; Δβ = 0.6 rad -> 0.2 rad/s; Δh = -1.5 m (rise) -> vz = -0.5 (NED: up is negative)
        (AvoidCommand("avoid", yaw_change_rad=0.6, height_change_m=-1.5, forward_m=3.0), (1.0, 0.0, -0.5, 0.2)),
        (AvoidCommand("hover_rotate"), (0.0, 0.0, 0.0, math.radians(60))),
        # servo camera axes (vx right, vy down, vz forward) -> body (forward, right, down)
        (ServoCommand("forward+up", vx=0.0, vy=-0.4, vz=1.5, yaw_rate=-0.3), (1.5, 0.0, -0.4, -0.3)),
    ],
)
def test_each_command_becomes_a_body_frame_velocity_setpoint(link, command, expected):
    peer, connect, _ = link
    vehicle = connect(frame="body_ned")
    since = time.monotonic()
    vehicle.send(command)
    msg = peer.wait_setpoint(lambda m: _near(m, expected), since)
    assert msg is not None, [_values(m) for _, m in peer.of_type(SETPOINT, since)]
    assert msg.get_msgId() == mavlink.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED == 84
    assert msg.coordinate_frame == mavlink.MAV_FRAME_BODY_NED
    ignore = (
        mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE
        | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
        | mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE
        | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
        | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
        | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
        | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    )
    assert msg.type_mask == ignore
    assert (msg.target_system, msg.target_component) == (1, 1)


def test_the_offset_frame_is_selectable(link):
    peer, connect, _ = link
    vehicle = connect(frame="body_offset_ned")
    since = time.monotonic()
    vehicle.send(AvoidCommand("slow"))
    msg = peer.wait_setpoint(lambda m: _near(m, (1.2, 0, 0, 0)), since)
    assert msg is not None and msg.coordinate_frame == mavlink.MAV_FRAME_BODY_OFFSET_NED


def test_stale_perception_turns_into_one_hover(link):
    peer, connect, lines = link
    vehicle = connect(perception_timeout_s=0.3, setpoint_hz=20.0)
    since = time.monotonic()
    vehicle.send(AvoidCommand("continue"))
    assert peer.wait_setpoint(lambda m: _near(m, (2.5, 0, 0, 0)), since) is not None
    hover = peer.wait_setpoint(lambda m: _near(m, (0, 0, 0, 0)), since, timeout=3)
    assert hover is not None
    assert lines.wait_for("no fresh perception for 0.3 s, hovering", timeout=2), lines
    time.sleep(0.5)  # the hover keeps streaming; the message is said once
    assert sum("no fresh perception" in line for line in lines) == 1
    recent = [m for _, m in peer.of_type(SETPOINT, time.monotonic() - 0.3)]
    assert recent and all(_near(m, (0, 0, 0, 0)) for m in recent)
    # a fresh command flies again
    since = time.monotonic()
    vehicle.send(AvoidCommand("slow"))
    assert peer.wait_setpoint(lambda m: _near(m, (1.2, 0, 0, 0)), since) is not None


def test_a_silent_vehicle_stops_the_setpoints(link):
    peer, connect, lines = link
    vehicle = connect(link_timeout_s=0.5, setpoint_hz=20.0, perception_timeout_s=5.0)
    since = time.monotonic()
    vehicle.send(AvoidCommand("continue"))
    assert peer.wait_setpoint(lambda m: _near(m, (2.5, 0, 0, 0)), since) is not None
    peer.beating.clear()
    assert lines.wait_for("no HEARTBEAT from the vehicle for 0.5 s, setpoints stopped", timeout=3), lines
    assert not vehicle.link_ok
    stopped = time.monotonic()
    vehicle.send(AvoidCommand("slow"))  # not sent while the link is down
    time.sleep(0.6)
    assert peer.of_type(SETPOINT, stopped + 0.05) == []
    assert peer.of_type("HEARTBEAT", stopped + 0.05)  # our heartbeat goes on, so the vehicle can come back
    # the vehicle returns: setpoints resume with a hover, not the stale command
    since = time.monotonic()
    peer.beating.set()
    assert vehicle.wait_link(timeout=3)
    assert lines.wait_for("again", timeout=2)
    first = peer.wait_setpoint(lambda m: True, since)
    assert first is not None and _near(first, (0, 0, 0, 0))
    assert all("\n" not in line for line in lines)
