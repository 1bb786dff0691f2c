"""Test support for the SimServer protocol tests: a stand-in vehicle and small pymavlink client helpers.

The stand-in follows :class:`loiterpath.sim.vehicle.SimVehicle`'s interface with trivial physics (it
flies straight at 20 m/s) so the MAVLink face is tested on its own; it is used in tests only.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional

os.environ.setdefault("MAVLINK20", "1")   # pymavlink clients speak MAVLink 2 (tests only)

from pymavlink import mavutil  # noqa: E402

if getattr(mavutil.mavlink, "WIRE_PROTOCOL_VERSION", "1.0") != "2.0":
    # mavutil was imported before the variable was set: load its MAVLink 2 dialect now, so that
    # mavwp (which reads the variable) and mavutil.mavlink (which builds its messages) agree.
    mavutil.set_dialect(mavutil.current_dialect)

from loiterpath.sim import start_simulator  # noqa: E402
from loiterpath.sim.vehicle import VehicleState  # noqa: E402

HOME = (47.397742, 8.545594, 488.0)
VALID_MODES = {0, 1, 2, 5, 6, 7, 10, 11, 12, 13, 15}


@dataclass
class StubEvent:
    kind: str
    seq: Optional[int] = None
    text: Optional[str] = None
    severity: Optional[int] = None


class StubVehicle:
    """Just enough of SimVehicle for protocol tests."""

    def __init__(self, home_lat: float = HOME[0], home_lon: float = HOME[1], home_alt_amsl_m: float = HOME[2],
                 *, params: Optional[dict] = None, **_: Any):
        self.home = (home_lat, home_lon, home_alt_amsl_m)
        self.params: dict[str, float] = {"AIRSPEED_CRUISE": 22.0, "NAVL1_PERIOD": 15.0, "NAVL1_DAMPING": 0.75,
                                         "ROLL_LIMIT_DEG": 65.0, "WP_RADIUS": 50.0, "WP_LOITER_RAD": 80.0}
        self.params.update(params or {})
        self.time_s = 0.0
        self.mode = 0
        self.armed = False
        self.current_seq = 0
        self.mission: list = []
        self.loads = 0
        self.guided: Optional[tuple] = None
        self._pending: list[StubEvent] = []
        self.lat, self.lon = home_lat, home_lon

    def load_mission(self, items) -> None:
        self.mission = list(items)
        self.loads += 1

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < len(self.mission):
            return False
        self.current_seq = seq
        self._pending.append(StubEvent("current", seq))
        return True

    def set_mode(self, mode: int) -> bool:
        if mode not in VALID_MODES:
            return False
        if mode != self.mode:
            self.mode = mode
            self._pending.append(StubEvent("mode", text=f"Mode {mode}", severity=6))
            if mode == 10 and self.current_seq == 0 and len(self.mission) > 1:
                self.current_seq = 1
                self._pending.append(StubEvent("current", 1))
        return True

    def arm(self) -> tuple[bool, str]:
        if self.params.get("ARMING_REFUSE", 0.0):
            return False, "PreArm: stand-in refuses"
        self.armed = True
        return True, ""

    def disarm(self) -> tuple[bool, str]:
        self.armed = False
        return True, ""

    def set_guided_target(self, lat, lon, rel_alt_m, radius_m=None) -> None:
        self.guided = (lat, lon, rel_alt_m, radius_m)

    def step(self, dt_s: float) -> list[StubEvent]:
        self.time_s += dt_s
        if self.armed:
            self.lat += 20.0 * dt_s / 111_320.0
        ev, self._pending = self._pending, []
        # a "reached" event every 5 sim seconds in AUTO, to exercise MISSION_ITEM_REACHED
        if self.mode == 10 and len(self.mission) > 1:
            if int(self.time_s / 5.0) != int((self.time_s - dt_s) / 5.0):
                ev.append(StubEvent("reached", self.current_seq))
                if self.current_seq + 1 < len(self.mission):
                    self.current_seq += 1
                    ev.append(StubEvent("current", self.current_seq))
        return ev

    def state(self) -> VehicleState:
        return VehicleState(time_s=self.time_s, lat=self.lat, lon=self.lon, alt_amsl_m=self.home[2] + 100.0,
                            rel_alt_m=100.0, vn=20.0 if self.armed else 0.0, ve=0.0, vd=0.0, roll=0.0, pitch=0.0,
                            yaw=0.0, airspeed_ms=20.0, groundspeed_ms=20.0, heading_deg=0.0, climb_ms=0.0,
                            throttle_pct=50.0, nav_roll_deg=0.0, nav_pitch_deg=0.0, nav_bearing_deg=0.0,
                            target_bearing_deg=0.0, wp_dist_m=100.0, xtrack_m=0.0, alt_error_m=0.0,
                            aspd_error_ms=0.0, gps_lat=self.lat, gps_lon=self.lon, armed=self.armed,
                            mode=self.mode, current_seq=self.current_seq, on_ground=not self.armed)


def start_stub(**kw: Any):
    """start_simulator with the stand-in vehicle (extra keywords go to start_simulator)."""
    params = kw.pop("params", None)
    return start_simulator(vehicle=StubVehicle(params=params), **kw)


def connect(conn_str: str, *, signing_key: Optional[bytes] = None, sysid: int = 255,
            link_id: Optional[int] = None, timeout_s: float = 20.0):
    """A pymavlink client that has seen the simulator's heartbeat."""
    m = mavutil.mavlink_connection(conn_str, source_system=sysid, source_component=190, dialect="ardupilotmega",
                                   autoreconnect=False)
    if signing_key is not None:
        m.setup_signing(signing_key, sign_outgoing=True, link_id=link_id)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is not None:
            m.target_system = hb.get_srcSystem()
            m.target_component = hb.get_srcComponent()
            return m
    m.close()
    raise AssertionError(f"no heartbeat from {conn_str}")


def wait_for(m, types, cond: Callable[[Any], bool] = lambda _m: True, timeout_s: float = 20.0):
    """The first message of ``types`` satisfying ``cond``, or None when the (generous) wait ends."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = m.recv_match(type=types, blocking=True, timeout=0.25)
        if msg is not None and cond(msg):
            return msg
    return None


def drain(m) -> None:
    while m.recv_match(blocking=False) is not None:
        pass


def command(m, cmd: int, *params: float, timeout_s: float = 20.0):
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(m.target_system, m.target_component, cmd, 0, *p)
    return wait_for(m, "COMMAND_ACK", lambda a: a.command == cmd, timeout_s)


def item_int(seq: int, command: int, lat: float, lon: float, alt: float, p1=0.0, p2=0.0, p3=0.0, p4=0.0,
             frame: int = 6, mission_type: int = 0):
    return mavutil.mavlink.MAVLink_mission_item_int_message(0, 0, seq, frame, command, 0, 1, p1, p2, p3, p4,
                                                            int(round(lat * 1e7)), int(round(lon * 1e7)), alt,
                                                            mission_type)


def upload(m, items, *, timeout_s: float = 20.0):
    """Upload MISSION_ITEM_INT messages answering the vehicle's requests; returns the final MISSION_ACK."""
    m.mav.mission_count_send(m.target_system, m.target_component, len(items), 0)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = m.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True,
                           timeout=0.25)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type == mavutil.mavlink.MAV_MISSION_INVALID_SEQUENCE:
                # the answer to an item sent twice (the vehicle re-asked before our reply reached
                # it, as under load): the upload goes on, as on ArduPilot
                continue
            return msg
        it = items[msg.seq]
        it.target_system, it.target_component = m.target_system, m.target_component
        m.mav.send(it)
    return None


def download(m, *, use_int: bool = True, mission_type: int = 0, timeout_s: float = 20.0):
    """List of MISSION_ITEM(_INT) the vehicle holds (home first), or None."""
    m.mav.mission_request_list_send(m.target_system, m.target_component, mission_type)
    cnt = wait_for(m, "MISSION_COUNT", timeout_s=timeout_s)
    if cnt is None:
        return None
    out = []
    for i in range(cnt.count):
        if use_int:
            m.mav.mission_request_int_send(m.target_system, m.target_component, i, mission_type)
        else:
            m.mav.mission_request_send(m.target_system, m.target_component, i, mission_type)
        it = wait_for(m, ["MISSION_ITEM_INT", "MISSION_ITEM"], lambda x: x.seq == i, timeout_s)
        if it is None:
            return None
        out.append(it)
    m.mav.mission_ack_send(m.target_system, m.target_component, 0, mission_type)
    return out
