"""The MAVLink link to an autopilot (PX4 offboard, ArduPilot guided): setpoints, heartbeat, failsafes.

A background thread sends this computer's ``HEARTBEAT``, reads the vehicle's, re-sends the current
setpoint at a steady rate (PX4 needs a stream above 2 Hz to stay in offboard mode, ArduPilot's guided
mode stops a velocity that is not renewed) and runs the two failsafes:

- no fresh perception (no :meth:`MavlinkVehicle.send`) for ``perception_timeout_s``: the setpoint
  becomes a hover (zero velocity and yaw rate), said once;
- the link silent (no ``HEARTBEAT`` from the vehicle for ``link_timeout_s``): setpoints stop,
  ``link_ok`` turns false, said once; when heartbeats return, the link resumes with a hover until
  the next fresh command.

pymavlink is an optional extra (``pip install 'uadlib[mavlink]'``); see docs/vehicle.md.
"""

from __future__ import annotations

import importlib
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from uadlib.vehicle.setpoints import FRAMES, HOVER, VELOCITY_YAW_RATE_MASK, Setpoint, VehicleLimits, to_setpoint

LOGGER = logging.getLogger("uadlib")
MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER = 6, 18
MAV_AUTOPILOT_INVALID = 8
MAV_COMP_ID_ONBOARD_COMPUTER = 191


class MavlinkUnavailable(ImportError):
    """pymavlink is not installed; the message names the extra to install."""


def load_mavutil() -> Any:
    """``pymavlink.mavutil``, or :class:`MavlinkUnavailable` with a one-line message naming the extra."""
    try:
        # imported by name: the optional dependency ships no type information for mypy to read
        mavutil = importlib.import_module("pymavlink.mavutil")
    except ImportError:
        raise MavlinkUnavailable(
            "the MAVLink link needs pymavlink: pip install 'uadlib[mavlink]' (or pip install pymavlink)"
        ) from None
    return mavutil


def _frame_id(frame: str | int) -> int:
    if isinstance(frame, int):
        return frame
    if frame not in FRAMES:
        raise ValueError(f"unknown MAVLink frame {frame!r}; expected one of {', '.join(FRAMES)} or a MAV_FRAME number")
    return FRAMES[frame]


class MavlinkVehicle:
    """Velocity and yaw-rate setpoints (``SET_POSITION_TARGET_LOCAL_NED``) to an autopilot over MAVLink.

    Args:
        connection: a pymavlink connection string (``udpout:127.0.0.1:14540``, ``udpin:0.0.0.0:14550``,
            ``tcp:127.0.0.1:5760``, ``/dev/ttyACM0`` with ``baud``).
        limits: speeds and rates the setpoints use and never exceed.
        frame: ``"body_ned"`` (default), ``"body_offset_ned"``, ``"local_ned"`` or a MAV_FRAME number.
        setpoint_hz: how often the current setpoint is re-sent.
        heartbeat_hz: how often this computer's HEARTBEAT goes out (>= 1).
        perception_timeout_s: a command older than this is replaced by a hover.
        link_timeout_s: a vehicle silent for this long stops the setpoints.
        target_system, target_component: the autopilot's ids (None: taken from its first HEARTBEAT).
        source_system, source_component: this computer's ids.
        as_gcs: announce as MAV_TYPE_GCS instead of MAV_TYPE_ONBOARD_CONTROLLER.
        on_event: gets each one-line message; default: a warning on the ``uadlib`` logger.
        min_leg_s, rotate_direction: how avoidance commands become velocities
            (:func:`~uadlib.vehicle.setpoints.from_avoid_command`).
        baud: serial speed, for serial connections.
    """

    def __init__(
        self,
        connection: str,
        limits: VehicleLimits | None = None,
        frame: str | int = "body_ned",
        setpoint_hz: float = 10.0,
        heartbeat_hz: float = 1.0,
        perception_timeout_s: float = 0.5,
        link_timeout_s: float = 3.0,
        target_system: int | None = None,
        target_component: int | None = None,
        source_system: int = 255,
        source_component: int = MAV_COMP_ID_ONBOARD_COMPUTER,
        as_gcs: bool = False,
        on_event: Callable[[str], None] | None = None,
        min_leg_s: float = 1.0,
        rotate_direction: float = 1.0,
        baud: int = 57600,
    ):
        if not heartbeat_hz >= 1.0:
            raise ValueError(f"heartbeat_hz must be >= 1 (MAVLink peers expect 1 Hz at least), got {heartbeat_hz}")
        for name, value in (
            ("setpoint_hz", setpoint_hz),
            ("perception_timeout_s", perception_timeout_s),
            ("link_timeout_s", link_timeout_s),
        ):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")
        mavutil = load_mavutil()
        self.connection_text = connection
        self.limits = limits or VehicleLimits()
        self.frame = _frame_id(frame)
        self.setpoint_period = 1.0 / setpoint_hz
        self.heartbeat_period = 1.0 / heartbeat_hz
        self.perception_timeout_s, self.link_timeout_s = float(perception_timeout_s), float(link_timeout_s)
        self.target_system, self.target_component = target_system, target_component
        self._mav_type = MAV_TYPE_GCS if as_gcs else MAV_TYPE_ONBOARD_CONTROLLER
        self._avoid_options = {"min_leg_s": float(min_leg_s), "rotate_direction": float(rotate_direction)}
        self._say = on_event if on_event is not None else LOGGER.warning
        self._conn = mavutil.mavlink_connection(
            connection, source_system=source_system, source_component=source_component, baud=baud
        )
        self._lock = threading.Lock()  # one writer at a time on the connection, and the state below
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self.current: Setpoint = HOVER
        self._last_command: float | None = None  # monotonic time of the last send()
        self._hovering_for_perception = False
        self._last_vehicle_heartbeat: float | None = None
        self._link_ok = False
        self._link_lost_once = False
        self.heartbeats_sent = 0
        self.setpoints_sent = 0
        self.vehicle_autopilot: int | None = None
        self._thread = threading.Thread(target=self._run, name="mavlink", daemon=True)
        self._thread.start()

    # --- state ---

    @property
    def link_ok(self) -> bool:
        """A HEARTBEAT came from the vehicle within ``link_timeout_s``: setpoints are being sent."""
        return self._link_ok

    def wait_link(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the vehicle's first HEARTBEAT; whether the link is up."""
        deadline = time.monotonic() + timeout
        while not self._link_ok and time.monotonic() < deadline and not self._stop.is_set():
            time.sleep(0.02)
        return self._link_ok

    # --- commands ---

    def send(self, command: Any) -> Setpoint:
        """Fly ``command`` (an avoidance ``Command``, a servo ``Command`` or a :class:`Setpoint`), clamped to the
        limits; it is sent now when the link is up and re-sent until the next command or the perception
        timeout. Returns the setpoint."""
        setpoint = to_setpoint(command, self.limits, **self._avoid_options)
        with self._lock:
            self.current = setpoint
            self._last_command = time.monotonic()
            self._hovering_for_perception = False
            if self._link_ok:
                self._transmit(setpoint)
        return setpoint

    def hover(self) -> Setpoint:
        """Hold position now (zero velocity and yaw rate)."""
        return self.send(HOVER)

    # --- the link thread ---

    def _time_boot_ms(self) -> int:
        return int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF

    def _transmit(self, sp: Setpoint) -> None:
        """One SET_POSITION_TARGET_LOCAL_NED (call with the lock held)."""
        self._conn.mav.set_position_target_local_ned_send(
            self._time_boot_ms(),
            self.target_system or 0,
            self.target_component or 0,
            self.frame,
            VELOCITY_YAW_RATE_MASK,
            0.0,
            0.0,
            0.0,
            sp.vx,
            sp.vy,
            sp.vz,
            0.0,
            0.0,
            0.0,
            0.0,
            sp.yaw_rate,
        )
        self.setpoints_sent += 1

    def _heartbeat(self) -> None:
        with self._lock:
            self._conn.mav.heartbeat_send(self._mav_type, MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self.heartbeats_sent += 1

    def _receive(self, now: float) -> None:
        for _ in range(100):  # bounded: a flood cannot starve the heartbeat
            msg = self._conn.recv_msg()
            if msg is None:
                return
            if msg.get_type() != "HEARTBEAT" or msg.autopilot == MAV_AUTOPILOT_INVALID:
                continue  # only an autopilot's heartbeat shows the vehicle is there
            if self.target_system is not None and msg.get_srcSystem() != self.target_system:
                continue
            if self.target_system is None:
                self.target_system, self.target_component = msg.get_srcSystem(), msg.get_srcComponent()
            self.vehicle_autopilot = msg.autopilot
            self._last_vehicle_heartbeat = now

    def _check_link(self, now: float) -> None:
        heard = self._last_vehicle_heartbeat
        ok = heard is not None and now - heard <= self.link_timeout_s
        if ok == self._link_ok:
            return
        with self._lock:
            self._link_ok = ok
            self.current = HOVER  # on loss and on return: nothing stale flies
            self._hovering_for_perception = False
            self._last_command = None
        where = f"MAVLink {self.connection_text}"
        if ok:
            again = " again" if self._link_lost_once else ""
            self._say(f"{where}: HEARTBEAT from system {self.target_system}{again}, sending setpoints (hover)")
        else:
            self._link_lost_once = True
            self._say(f"{where}: no HEARTBEAT from the vehicle for {self.link_timeout_s:g} s, setpoints stopped")

    def _check_perception(self, now: float) -> None:
        with self._lock:
            last = self._last_command
            if last is None or self._hovering_for_perception or now - last <= self.perception_timeout_s:
                return
            self._hovering_for_perception = True
            self.current = HOVER
            if self._link_ok:
                self._transmit(HOVER)
        self._say(f"MAVLink {self.connection_text}: no fresh perception for {self.perception_timeout_s:g} s, hovering")

    def _run(self) -> None:
        next_heartbeat = next_setpoint = time.monotonic()
        tick = min(self.setpoint_period, self.heartbeat_period, 0.05) / 2
        while not self._stop.is_set():
            now = time.monotonic()
            self._receive(now)
            if now >= next_heartbeat:
                self._heartbeat()
                next_heartbeat = max(next_heartbeat + self.heartbeat_period, now)
            self._check_link(now)
            self._check_perception(now)
            if now >= next_setpoint:
                with self._lock:
                    if self._link_ok:
                        self._transmit(self.current)
                next_setpoint = now + self.setpoint_period
            self._stop.wait(tick)

    def close(self) -> None:
        """Send a last hover (if the link is up), stop the thread and close the connection."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=2.0)
        with self._lock:
            if self._link_ok:
                self._transmit(HOVER)
            self._conn.close()

    def __enter__(self) -> MavlinkVehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
