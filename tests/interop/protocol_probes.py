"""Client probes of what a ground station sees from a MAVLink vehicle, run the same way against real
ArduPlane SITL and the embedded simulator (tests/interop/test_protocol_probes.py compares them).

Every probe takes a :class:`Client` (one pymavlink connection, every message it receives logged with
the vehicle's own clock) and returns plain JSON-able observations. Times and rates are in the
vehicle's SIM time (the largest ``time_boot_ms`` seen), so the speed-up does not matter.
``measure_arduplane.py`` runs them once on ArduPlane and saves ``arduplane_observations.json``.
"""

from __future__ import annotations

import math
import os
import struct
import time
from collections import Counter
from typing import Any, Callable, Iterable, Optional

os.environ.setdefault("MAVLINK20", "1")   # the probes speak MAVLink 2, as ground stations do

from pymavlink import mavutil  # noqa: E402

if getattr(mavutil.mavlink, "WIRE_PROTOCOL_VERSION", "1.0") != "2.0":
    mavutil.set_dialect(mavutil.current_dialect)

M = mavutil.mavlink

#: Messages asked for with REQUEST_MESSAGE and SET_MESSAGE_INTERVAL (ground stations ask for these).
ASKED_MESSAGES = {
    "AUTOPILOT_VERSION": 148, "HOME_POSITION": 242, "EXTENDED_SYS_STATE": 245, "BATTERY_STATUS": 147,
    "SYS_STATUS": 1, "GPS_RAW_INT": 24, "GLOBAL_POSITION_INT": 33, "ATTITUDE": 30, "VFR_HUD": 74,
    "RC_CHANNELS": 65, "SERVO_OUTPUT_RAW": 36, "EKF_STATUS_REPORT": 193, "WIND": 168, "SYSTEM_TIME": 2,
    "MISSION_CURRENT": 42, "NAV_CONTROLLER_OUTPUT": 62, "PROTOCOL_VERSION": 300, "TIMESYNC": 111,
    "CAMERA_INFORMATION": 259, "FLIGHT_INFORMATION": 264, "COMPONENT_INFORMATION": 395,
    "AVAILABLE_MODES": 435, "UNKNOWN_12345": 12345,
}
#: Parameters the embedded simulator serves (their ArduPlane types are probed).
PROBED_PARAMS = ["AIRSPEED_CRUISE", "AIRSPEED_MIN", "AIRSPEED_MAX", "ROLL_LIMIT_DEG", "PTCH_LIM_MAX_DEG",
                 "PTCH_LIM_MIN_DEG", "NAVL1_PERIOD", "NAVL1_DAMPING", "NAVL1_XTRACK_I", "NAVL1_LIM_BANK",
                 "WP_RADIUS", "WP_MAX_RADIUS", "WP_LOITER_RAD", "RTL_RADIUS", "RTL_ALTITUDE", "TKOFF_ALT",
                 "TKOFF_DIST", "TECS_CLMB_MAX", "TECS_SINK_MAX", "TECS_TIME_CONST", "TRIM_THROTTLE", "THR_MAX",
                 "ARSPD_USE", "SYSID_THISMAV", "ARMING_CHECK", "FENCE_ENABLE", "BATT_MONITOR", "SR0_POSITION"]


def param_id(m: Any) -> str:
    pid = m.param_id
    if isinstance(pid, (bytes, bytearray)):
        pid = pid.decode("ascii", "replace")
    return pid.rstrip("\x00")


class Client:
    """One ground-station connection: ``connect`` string (``tcp:...`` or ``udpout:...``); logs
    (sim_time_s, message) for everything received; sends a GCS HEARTBEAT every wall second."""

    def __init__(self, connect: str, sysid: int = 255, compid: int = 190):
        self.conn = mavutil.mavlink_connection(connect, source_system=sysid, source_component=compid,
                                               autoreconnect=False)
        self.mav = self.conn.mav
        self.log: list[tuple[float, Any]] = []
        self.sim_time_s = 0.0
        self.target = (1, 1)
        self._last_hb = 0.0
        self._last_ts = 0.0
        self.keep_time = False    # ask for TIMESYNC 4 times a wall second (a clock when streams are off)
        self.timings: dict[str, float] = {}
        self.heartbeat()

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass

    def heartbeat(self) -> None:
        self._last_hb = time.monotonic()
        self.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _recv_one(self, timeout: float) -> Optional[Any]:
        if time.monotonic() - self._last_hb > 1.0:
            self.heartbeat()
        if self.keep_time and time.monotonic() - self._last_ts > 0.25:
            self._last_ts = time.monotonic()
            self.mav.timesync_send(0, 1)
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is None or m.get_type() == "BAD_DATA":
            return None
        tb = getattr(m, "time_boot_ms", None)
        if m.get_srcComponent() == self.target[1]:
            if tb is not None:
                self.sim_time_s = max(self.sim_time_s, tb / 1000.0)
            elif m.get_type() == "TIMESYNC":   # the vehicle's clock in ns (its request, or its answer)
                ns = int(m.ts1) if int(m.tc1) == 0 else int(m.tc1)
                if 0 < ns < 10**15:
                    self.sim_time_s = max(self.sim_time_s, ns / 1e9)
        self.log.append((self.sim_time_s, m))
        return m

    def pump(self, wall_s: float) -> None:
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self._recv_one(min(0.1, max(0.0, end - time.monotonic())))

    def wait(self, pred: Callable[[Any], bool], timeout_s: float = 5.0) -> Optional[Any]:
        """The first message from now on with ``pred(m)`` true, or None after ``timeout_s`` wall seconds."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            m = self._recv_one(min(0.1, max(0.0, end - time.monotonic())))
            if m is not None and pred(m):
                return m
        return None

    def wait_type(self, mtype: str, timeout_s: float = 5.0, **fields: Any) -> Optional[Any]:
        return self.wait(lambda m: m.get_type() == mtype and all(getattr(m, k) == v for k, v in fields.items()),
                         timeout_s)

    def run_sim(self, sim_s: float, wall_timeout_s: float = 60.0) -> None:
        """Receive until ``sim_s`` more seconds of vehicle time have passed."""
        if self.sim_time_s == 0.0:
            self.wait(lambda m: self.sim_time_s > 0.0, wall_timeout_s)
        t_end = self.sim_time_s + sim_s
        self.wait(lambda m: self.sim_time_s >= t_end, wall_timeout_s)

    def mark(self) -> int:
        return len(self.log)

    def since(self, mark: int, mtype: Optional[str] = None) -> list[Any]:
        return [m for _, m in self.log[mark:] if mtype is None or m.get_type() == mtype]

    def command_long(self, cmd: int, *params: float, timeout_s: float = 3.0) -> Optional[int]:
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(*self.target, cmd, 0, *p)
        ack = self.wait_type("COMMAND_ACK", timeout_s, command=cmd)
        return None if ack is None else int(ack.result)

    def command_int(self, cmd: int, p1: float = 0, p2: float = 0, p3: float = 0, p4: float = 0, x: int = 0,
                    y: int = 0, z: float = 0, frame: int = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                    timeout_s: float = 3.0) -> Optional[int]:
        self.mav.command_int_send(*self.target, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z)
        ack = self.wait_type("COMMAND_ACK", timeout_s, command=cmd)
        return None if ack is None else int(ack.result)

    def texts(self, mark: int = 0) -> list[str]:
        return [t.text for t in self.since(mark, "STATUSTEXT")]

    def last(self, mtype: str) -> Optional[Any]:
        for _, m in reversed(self.log):
            if m.get_type() == mtype:
                return m
        return None


def vehicle_messages(client: Client, mark: int = 0) -> list[tuple[float, Any]]:
    sys_, comp = client.target
    return [(t, m) for t, m in client.log[mark:] if m.get_srcSystem() == sys_ and m.get_srcComponent() == comp]


# ---------------------------------------------------------------------------------------------- probes
def heartbeat_fields(m: Any) -> dict:
    return {"type": int(m.type), "autopilot": int(m.autopilot), "base_mode": int(m.base_mode),
            "custom_mode": int(m.custom_mode), "system_status": int(m.system_status),
            "mavlink_version": int(m.mavlink_version)}


def sys_status_fields(m: Any) -> dict:
    return {"present": int(m.onboard_control_sensors_present), "enabled": int(m.onboard_control_sensors_enabled),
            "health": int(m.onboard_control_sensors_health), "voltage_battery": int(m.voltage_battery),
            "current_battery": int(m.current_battery), "battery_remaining": int(m.battery_remaining),
            "present_ext": int(getattr(m, "onboard_control_sensors_present_extended", 0)),
            "enabled_ext": int(getattr(m, "onboard_control_sensors_enabled_extended", 0)),
            "health_ext": int(getattr(m, "onboard_control_sensors_health_extended", 0))}


def probe_boot(client: Client, sim_s: float = 20.0) -> dict:
    """From connection on: the HEARTBEAT (type, autopilot, modes, status) changes, SYS_STATUS bits
    as they change, and the STATUSTEXTs, with their sim times."""
    mark = client.mark()
    client.run_sim(sim_s)
    hbs, sss = [], []
    for t, m in vehicle_messages(client, mark):
        if m.get_type() == "HEARTBEAT":
            f = heartbeat_fields(m)
            if not hbs or hbs[-1][1] != f:
                hbs.append((round(t, 1), f))
        elif m.get_type() == "SYS_STATUS":
            f = sys_status_fields(m)
            key = {k: f[k] for k in ("present", "enabled", "health")}
            if not sss or {k: sss[-1][1][k] for k in key} != key:
                sss.append((round(t, 1), f))
    return {"heartbeats": hbs, "sys_status": sss, "texts": client.texts(mark)}


def probe_streams(client: Client, sim_s: float = 30.0) -> dict:
    """Message types the vehicle sends unasked and their rates (Hz of sim time)."""
    client.run_sim(1.0)
    mark = client.mark()
    t0 = client.sim_time_s
    client.run_sim(sim_s)
    span = max(client.sim_time_s - t0, 1e-3)
    counts = Counter(m.get_type() for _, m in vehicle_messages(client, mark))
    return {"span_s": round(span, 2), "rates_hz": {k: round(v / span, 3) for k, v in sorted(counts.items())}}


def probe_request_data_stream(client: Client) -> dict:
    """REQUEST_DATA_STREAM: all streams off (rate 0, stop), then POSITION at 4 Hz, then EXTRA1 at 2 Hz."""
    out: dict = {}
    client.keep_time = True
    for label, stream_id, rate, start in (("all_off", M.MAV_DATA_STREAM_ALL, 0, 0),
                                          ("position_4hz", M.MAV_DATA_STREAM_POSITION, 4, 1),
                                          ("extra1_2hz", M.MAV_DATA_STREAM_EXTRA1, 2, 1)):
        for _ in range(2):   # as MAVProxy does: sent more than once, it is not acknowledged
            client.mav.request_data_stream_send(*client.target, stream_id, rate, start)
        client.run_sim(2.0)
        mark = client.mark()
        t0 = client.sim_time_s
        client.run_sim(8.0)
        span = max(client.sim_time_s - t0, 1e-3)
        counts = Counter(m.get_type() for _, m in vehicle_messages(client, mark) if m.get_type() != "TIMESYNC")
        out[label] = {k: round(v / span, 3) for k, v in sorted(counts.items())}
    client.keep_time = False
    return out


def _read_param(client: Client, name: str, timeout_s: float = 1.5) -> Optional[dict]:
    client.mav.param_request_read_send(*client.target, name.encode(), -1)
    m = client.wait(lambda m: m.get_type() == "PARAM_VALUE" and param_id(m) == name, timeout_s)
    if m is None:
        return None
    return {"value": float(m.param_value), "type": int(m.param_type), "count": int(m.param_count),
            "index": int(m.param_index)}


def probe_params(client: Client) -> dict:
    """Types and values of the simulator's parameters, answers to unknown names and indices, typed
    storage (78.6 into an INT16), PARAM_SET of an unknown name."""
    out: dict = {"params": {}}
    for name in PROBED_PARAMS:
        out["params"][name] = _read_param(client, name)
    counts = {p["count"] for p in out["params"].values() if p}
    out["count"] = max(counts) if counts else None

    mark = client.mark()
    client.mav.param_request_read_send(*client.target, b"NO_SUCH_PARAM", -1)
    client.pump(0.3)
    client.run_sim(3.0, 5.0)
    out["unknown_read"] = {"param_values": [param_id(m) for m in client.since(mark, "PARAM_VALUE")],
                           "texts": client.texts(mark)}
    mark = client.mark()
    client.mav.param_request_read_send(*client.target, b"", 30000)
    client.run_sim(3.0, 5.0)
    out["bad_index_read"] = {"param_values": [param_id(m) for m in client.since(mark, "PARAM_VALUE")],
                             "texts": client.texts(mark)}
    mark = client.mark()
    client.mav.param_request_read_send(*client.target, b"", 0)
    m = client.wait(lambda m: m.get_type() == "PARAM_VALUE" and int(m.param_index) == 0, 3.0)
    out["index0_read"] = None if m is None else {"name": param_id(m), "type": int(m.param_type)}

    mark = client.mark()
    client.mav.param_set_send(*client.target, b"NO_SUCH_PARAM", 1.0, M.MAV_PARAM_TYPE_REAL32)
    client.run_sim(3.0, 5.0)
    out["unknown_set"] = {"param_values": [param_id(m) for m in client.since(mark, "PARAM_VALUE")],
                          "texts": client.texts(mark)}

    before = _read_param(client, "WP_LOITER_RAD")
    sets = {}
    for label, value, ptype in (("int16_as_real32", 78.6, M.MAV_PARAM_TYPE_REAL32),
                                ("int16_as_int16", 77.0, M.MAV_PARAM_TYPE_INT16),
                                ("int16_negative", -79.7, M.MAV_PARAM_TYPE_REAL32),
                                ("int16_overflow", 40000.0, M.MAV_PARAM_TYPE_REAL32)):
        client.mav.param_set_send(*client.target, b"WP_LOITER_RAD", value, ptype)
        echo = client.wait(lambda m: m.get_type() == "PARAM_VALUE" and param_id(m) == "WP_LOITER_RAD", 2.0)
        sets[label] = {"sent": value, "echo": None if echo is None else float(echo.param_value),
                       "echo_type": None if echo is None else int(echo.param_type),
                       "read_back": (_read_param(client, "WP_LOITER_RAD") or {}).get("value")}
    if before:
        client.mav.param_set_send(*client.target, b"WP_LOITER_RAD", before["value"], before["type"])
        client.wait(lambda m: m.get_type() == "PARAM_VALUE" and param_id(m) == "WP_LOITER_RAD", 2.0)
    client.mav.param_set_send(*client.target, b"AIRSPEED_CRUISE", 22.37, M.MAV_PARAM_TYPE_REAL32)
    echo = client.wait(lambda m: m.get_type() == "PARAM_VALUE" and param_id(m) == "AIRSPEED_CRUISE", 2.0)
    sets["real32"] = {"sent": 22.37, "echo": None if echo is None else float(echo.param_value)}
    client.mav.param_set_send(*client.target, b"AIRSPEED_CRUISE", 22.0, M.MAV_PARAM_TYPE_REAL32)
    client.wait(lambda m: m.get_type() == "PARAM_VALUE" and param_id(m) == "AIRSPEED_CRUISE", 2.0)
    out["sets"] = sets
    return out


def probe_request_message(client: Client) -> dict:
    """REQUEST_MESSAGE (512) for each of :data:`ASKED_MESSAGES`: the ack and whether it came."""
    out = {}
    for name, mid in ASKED_MESSAGES.items():
        mark = client.mark()
        client.mav.command_long_send(*client.target, M.MAV_CMD_REQUEST_MESSAGE, 0, mid, 0, 0, 0, 0, 0, 0)
        ack = client.wait_type("COMMAND_ACK", 3.0, command=M.MAV_CMD_REQUEST_MESSAGE)
        client.pump(0.15)
        got = any(m.get_msgId() == mid for m in client.since(mark))
        out[name] = {"result": None if ack is None else int(ack.result), "sent": got}
    return out


def probe_message_interval(client: Client) -> dict:
    """SET_MESSAGE_INTERVAL (511) at 2 Hz for each of :data:`ASKED_MESSAGES`, then back to default
    (interval 0); the acks and the measured rate of a few."""
    out = {}
    for name, mid in ASKED_MESSAGES.items():
        r = client.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 500000, 0)
        out[name] = {"result": r}
    mark = client.mark()
    t0 = client.sim_time_s
    client.run_sim(5.0)
    span = max(client.sim_time_s - t0, 1e-3)
    counts = Counter(m.get_type() for _, m in vehicle_messages(client, mark))
    for name in out:
        out[name]["rate_hz"] = round(counts.get(name, 0) / span, 2)
    for name, mid in ASKED_MESSAGES.items():
        out[name]["reset_result"] = client.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 0, 0)
    # GET_MESSAGE_INTERVAL-like query through REQUEST_MESSAGE(MESSAGE_INTERVAL) is rare; not probed
    return out


def _autopilot_version_fields(m: Any) -> dict:
    caps = int(m.capabilities)
    names = [n for n, e in M.enums["MAV_PROTOCOL_CAPABILITY"].items() if caps & n and n & (n - 1) == 0]
    return {"capabilities": caps,
            "capability_names": sorted(M.enums["MAV_PROTOCOL_CAPABILITY"][n].name for n in names),
            "flight_sw_version": int(m.flight_sw_version), "middleware_sw_version": int(m.middleware_sw_version),
            "os_sw_version": int(m.os_sw_version), "board_version": int(m.board_version),
            "flight_custom_version": bytes(m.flight_custom_version).hex(),
            "os_custom_version": bytes(m.os_custom_version).hex(),
            "vendor_id": int(m.vendor_id), "product_id": int(m.product_id), "uid": int(m.uid)}


def probe_autopilot_version(client: Client) -> dict:
    """AUTOPILOT_VERSION as REQUEST_MESSAGE and REQUEST_AUTOPILOT_CAPABILITIES give it."""
    client.mav.command_long_send(*client.target, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    m = client.wait_type("AUTOPILOT_VERSION", 3.0)
    out = {"request_message": None if m is None else _autopilot_version_fields(m)}
    r = client.command_long(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    m2 = client.wait_type("AUTOPILOT_VERSION", 3.0)
    out["capabilities_command"] = {"result": r, "sent": m2 is not None}
    return out


def probe_timesync(client: Client) -> dict:
    """TIMESYNC request (tc1 = 0): is it answered, with ts1 echoed and tc1 set."""
    ts1 = 123456789012
    client.mav.timesync_send(0, ts1)
    m = client.wait(lambda m: m.get_type() == "TIMESYNC" and int(m.ts1) == ts1, 3.0)
    return {"answered": m is not None, "tc1_nonzero": bool(m is not None and int(m.tc1) != 0),
            "tc1_ns_vs_boot": None if m is None else round(int(m.tc1) / 1e9 - client.sim_time_s, 1)}


def _upload(client: Client, items: list[tuple], timeout_s: float = 20.0) -> Optional[int]:
    """Upload MISSION_ITEM_INTs (seq, frame, cmd, p1..p4, lat, lon, alt); the final MISSION_ACK type.
    A NO_SPACE answer right after boot (storage not ready) is retried."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        client.mav.mission_count_send(*client.target, len(items), 0)
        while time.monotonic() < end:
            m = client.wait(lambda m: m.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"),
                            2.0)
            if m is None:
                break
            if m.get_type() == "MISSION_ACK":
                if int(m.type) == M.MAV_MISSION_NO_SPACE and len(items) < 10:
                    time.sleep(0.5)
                    break
                return int(m.type)
            seq = int(m.seq)
            s, frame, cmd, p1, p2, p3, p4, lat, lon, alt = items[seq]
            client.mav.mission_item_int_send(*client.target, s, frame, cmd, 0, 1, p1, p2, p3, p4,
                                             int(round(lat * 1e7)), int(round(lon * 1e7)), alt, 0)
    return None


def _download(client: Client) -> Optional[list[dict]]:
    client.mav.mission_request_list_send(*client.target, 0)
    c = client.wait_type("MISSION_COUNT", 3.0)
    if c is None:
        return None
    items = []
    for seq in range(int(c.count)):
        client.mav.mission_request_int_send(*client.target, seq, 0)
        m = client.wait(lambda m: m.get_type() == "MISSION_ITEM_INT" and int(m.seq) == seq, 3.0)
        if m is None:
            return None
        items.append({"seq": seq, "command": int(m.command), "frame": int(m.frame),
                      "lat": int(m.x) / 1e7, "lon": int(m.y) / 1e7, "alt": float(m.z),
                      "params": [float(m.param1), float(m.param2), float(m.param3), float(m.param4)]})
    client.mav.mission_ack_send(*client.target, 0, 0)
    return items


def probe_mission_home(client: Client, home: tuple[float, float, float]) -> dict:
    """Upload a mission whose item 0 is far from home; download: what item 0 reads back as."""
    lat, lon, alt = home
    items = [(0, 0, 16, 0, 0, 0, 0, lat + 0.01, lon + 0.01, alt + 123.0),
             (1, 3, 16, 0, 0, 0, 0, lat + 0.005, lon, 100.0),
             (2, 3, 17, 0, 0, 0, 0, lat, lon + 0.005, 100.0)]
    result = _upload(client, items)
    got = _download(client) or []
    out: dict = {"upload_result": result, "count": len(got)}
    if got:
        i0 = got[0]
        out["item0"] = {"command": i0["command"], "frame": i0["frame"],
                        "d_lat_deg": round(i0["lat"] - lat, 6), "d_lon_deg": round(i0["lon"] - lon, 6),
                        "d_alt_m": round(i0["alt"] - alt, 1), "params": i0["params"]}
    return out


def _mode_is(client: Client, mode: int, timeout_s: float = 5.0) -> bool:
    return client.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == client.target[1]
                       and int(m.custom_mode) == mode, timeout_s) is not None


def probe_ground_commands(client: Client) -> dict:
    """Commands a ground station sends on the ground, disarmed: speed, unknown, home, mode changes
    (the SET_MODE message and DO_SET_MODE, to a real and to an unknown mode), MISSION_START."""
    out = {}
    out["do_change_speed"] = client.command_long(M.MAV_CMD_DO_CHANGE_SPEED, 0, 20, -1)
    out["unknown_command"] = client.command_long(31999)
    out["get_home_position"] = client.command_long(M.MAV_CMD_GET_HOME_POSITION)
    mark = client.mark()
    client.mav.set_mode_send(client.target[0], M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 5)
    ack = client.wait_type("COMMAND_ACK", 3.0, command=11)
    out["set_mode_msg_fbwa"] = None if ack is None else int(ack.result)
    out["fbwa_heartbeat"] = _mode_is(client, 5, 3.0)
    out["do_set_mode_unknown"] = client.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 99)
    out["do_set_mode_no_custom_flag"] = client.command_long(M.MAV_CMD_DO_SET_MODE, 0, 10)
    out["do_set_mode_auto"] = client.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 10)
    out["mission_start_disarmed"] = client.command_long(M.MAV_CMD_MISSION_START, 0, 0)
    out["do_set_mode_manual"] = client.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0)
    out["manual_heartbeat"] = _mode_is(client, 0, 3.0)
    out["disarm_when_disarmed"] = client.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    client.run_sim(1.0)
    out["mode_texts"] = client.texts(mark)
    return out


def probe_arm_and_fly(client: Client, home: tuple[float, float, float]) -> dict:
    """Wait for arming to be possible, arm (ack, texts, HEARTBEAT status, SYS_STATUS bits), TAKEOFF,
    then in flight: DO_CHANGE_SPEED, DO_REPOSITION (COMMAND_LONG and COMMAND_INT), the HEARTBEAT."""
    out: dict = {}
    client.run_sim(2.0)
    ss = client.last("SYS_STATUS")
    out["disarmed_sys_status"] = sys_status_fields(ss) if ss else None
    hb = client.last("HEARTBEAT")
    out["disarmed_heartbeat"] = heartbeat_fields(hb) if hb else None
    mark = client.mark()
    result = None
    end = time.monotonic() + 60.0
    attempt = mark
    while time.monotonic() < end:
        attempt = client.mark()
        result = client.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if result == M.MAV_RESULT_ACCEPTED:
            break
        client.run_sim(2.0, 5.0)
    out["arm_result"] = result
    out["arm_again"] = client.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    client.run_sim(2.0)               # ArduPlane says "Throttle armed" a little after the ACK
    out["arm_texts"] = [t for t in client.texts(attempt) if not t.startswith("PreArm")]
    client.run_sim(3.0)
    hb = [m for m in client.since(mark, "HEARTBEAT") if m.get_srcComponent() == client.target[1]]
    out["armed_ground_heartbeat"] = heartbeat_fields(hb[-1]) if hb else None
    ss = client.last("SYS_STATUS")
    out["armed_ground_sys_status"] = sys_status_fields(ss) if ss else None

    mark = client.mark()
    out["takeoff_mode_result"] = client.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 13)
    climbed = client.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt > 40000, 60.0)
    out["reached_40m"] = climbed is not None
    client.run_sim(3.0)
    out["takeoff_texts"] = client.texts(mark)
    hb = client.last("HEARTBEAT")
    out["flying_heartbeat"] = heartbeat_fields(hb) if hb else None
    ss = client.last("SYS_STATUS")
    out["flying_sys_status"] = sys_status_fields(ss) if ss else None
    mark = client.mark()
    out["takeoff_do_change_speed"] = client.command_long(M.MAV_CMD_DO_CHANGE_SPEED, 0, 25, -1)
    lat, lon, _ = home
    tgt = (lat + 0.004, lon + 0.004)
    out["reposition_long"] = client.command_long(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, tgt[0], tgt[1], 80)
    out["reposition_int"] = client.command_int(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0,
                                               int(tgt[0] * 1e7), int(tgt[1] * 1e7), 80)
    out["guided_after_reposition"] = _mode_is(client, 15, 3.0)
    out["guided_do_change_speed"] = client.command_long(M.MAV_CMD_DO_CHANGE_SPEED, 0, 25, -1)
    out["guided_do_change_speed_out_of_range"] = client.command_long(M.MAV_CMD_DO_CHANGE_SPEED, 0, 99, -1)
    out["guided_do_change_speed_groundspeed"] = client.command_long(M.MAV_CMD_DO_CHANGE_SPEED, 1, 12, -1)
    smark = client.mark()
    t0 = client.sim_time_s
    client.run_sim(12.0)
    span = max(client.sim_time_s - t0, 1e-3)
    counts = Counter(m.get_type() for _, m in vehicle_messages(client, smark))
    out["flying_rates_hz"] = {k: round(v / span, 3) for k, v in sorted(counts.items())}
    hb = client.last("HEARTBEAT")
    out["guided_heartbeat"] = heartbeat_fields(hb) if hb else None
    out["flying_texts"] = client.texts(mark)
    # back to ground-station-neutral: LOITER; disarm in the air is refused
    mark = client.mark()
    out["disarm_in_air"] = client.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    out["disarm_texts"] = client.texts(mark)
    return out


_FTP_HEAD = "<HBBBBBBI"


def _ftp(client: Client, seq: int, session: int, opcode: int, offset: int = 0, size: int = 0,
         data: bytes = b"", timeout_s: float = 3.0) -> list[tuple]:
    """One FTP request; the replies answering it (header fields + data), until a burst completes."""
    body = struct.pack(_FTP_HEAD, seq, session, opcode, size or len(data), 0, 0, 0, offset) + data
    client.mav.file_transfer_protocol_send(0, *client.target, list(body.ljust(251, b"\0")))
    out = []
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = client.wait(lambda m: m.get_type() == "FILE_TRANSFER_PROTOCOL", max(0.05, end - time.monotonic()))
        if m is None:
            break
        raw = bytes(m.payload)
        h = struct.unpack_from(_FTP_HEAD, raw)
        if h[4] != opcode or (opcode == 5 and h[2] == 128 and h[7] != offset):
            continue                    # another request's answer (a burst still arriving, a stale read)
        out.append((*h, raw[12:12 + h[3]]))
        if opcode != 15 or h[2] == 129 or h[5]:
            break
    return out


def probe_ftp_params(client: Client) -> dict:
    """MAVLink FTP as MAVProxy uses it: @PARAM/param.pck (open, burst read, read), a missing file, an
    unknown opcode. The file is decoded with MAVProxy's own decoder."""
    from MAVProxy.modules.lib.param_ftp import ftp_param_decode

    out: dict = {}
    opened = _ftp(client, 10, 3, 4, data=b"@PARAM/param.pck")
    out["open"] = None if not opened else {"opcode": opened[0][2], "session": opened[0][1], "size": opened[0][3]}
    length = struct.unpack("<I", opened[0][8][:4])[0] if opened and opened[0][2] == 128 else 0
    # burst reads from where the last burst ended (as MAVProxy does): ArduPilot ends a burst every
    # so many packets, and answers a plain ReadFile of this file with a NAK (measured)
    content = bytearray()
    seq, tries = 11, 0
    while length and tries < 50:
        burst = _ftp(client, seq, 3, 15, len(content), 239)
        seq, tries = (seq + 1) & 0xFFFF, tries + 1
        before = len(content)
        for h in burst:
            if h[2] == 128 and h[7] == len(content):
                content += h[8]
        if burst and burst[-1][2] == 129:
            out["burst_stopped_by"] = burst[-1][8][0]
            break
        if len(content) == before:
            break
    eof = _ftp(client, seq, 3, 5, length, 239)
    out["eof_nak"] = eof[0][8][0] if eof and eof[0][2] == 129 else None
    out["terminate"] = [h[2] for h in _ftp(client, seq + 1, 3, 1)]
    missing = _ftp(client, seq + 2, 4, 4, data=b"/no/such/file")
    out["missing_file_nak"] = missing[0][8][0] if missing and missing[0][2] == 129 else None
    unknown = _ftp(client, seq + 3, 4, 200)
    out["unknown_opcode_nak"] = unknown[0][8][0] if unknown and unknown[0][2] == 129 else None
    out["length"] = length
    out["read"] = len(content)
    # the size OpenFileRO reports is an upper bound on ArduPilot (16812 for 15617 bytes): read to EOF
    decoded = ftp_param_decode(bytes(content)) if content else None
    if decoded is None:
        out["params"] = None
        return out
    table = {name.decode(): (value, ptype) for name, value, ptype in decoded.params}
    out["count"] = len(table)
    out["params"] = {n: table.get(n) for n in PROBED_PARAMS}
    return out


def named_type(t: Optional[int]) -> str:
    if t is None:
        return "none"
    return M.enums["MAV_PARAM_TYPE"][t].name.replace("MAV_PARAM_TYPE_", "") if t in M.enums["MAV_PARAM_TYPE"] else str(t)


def result_name(r: Optional[int]) -> str:
    if r is None:
        return "no ack"
    return M.enums["MAV_RESULT"][r].name.replace("MAV_RESULT_", "") if r in M.enums["MAV_RESULT"] else str(r)


def run_all(client: Client, home: tuple[float, float, float], include: Iterable[str] = ()) -> dict:
    """Every probe in order (the flight and REQUEST_DATA_STREAM last: they change the vehicle)."""
    out: dict = {}
    steps = [("boot", lambda: probe_boot(client)), ("streams", lambda: probe_streams(client)),
             ("params", lambda: probe_params(client)), ("ftp_params", lambda: probe_ftp_params(client)),
             ("autopilot_version", lambda: probe_autopilot_version(client)),
             ("timesync", lambda: probe_timesync(client)), ("request_message", lambda: probe_request_message(client)),
             ("message_interval", lambda: probe_message_interval(client)),
             ("mission_home", lambda: probe_mission_home(client, home)),
             ("ground_commands", lambda: probe_ground_commands(client)),
             ("flight", lambda: probe_arm_and_fly(client, home)),
             ("request_data_stream", lambda: probe_request_data_stream(client))]
    include = set(include)
    for name, fn in steps:
        if include and name not in include:
            continue
        t0 = time.monotonic()
        out[name] = fn()
        client.timings[name] = round(time.monotonic() - t0, 1)
    out["timings_wall_s"] = dict(client.timings)
    return out


def sensor_bits(value: int) -> list[str]:
    return sorted(e.name.replace("MAV_SYS_STATUS_", "") for n, e in M.enums["MAV_SYS_STATUS_SENSOR"].items()
                  if value & n and n & (n - 1) == 0 and n < 2**32)


def finite(x: float) -> bool:
    return math.isfinite(x)
