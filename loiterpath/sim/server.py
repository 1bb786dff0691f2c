"""The embedded simulator's MAVLink face: an ArduPlane-like MAVLink 2 endpoint over UDP and TCP.

:class:`SimServer` owns one vehicle (an object with :class:`loiterpath.sim.vehicle.SimVehicle`'s
interface) and one thread. The thread steps the physics in fixed sim-time steps at ``speedup`` times
real time, answers every client (UDP ``udpin``-style: whoever sends is answered; TCP: several clients)
and streams telemetry per link at the requested rates, counted in SIM time (``time_boot_ms`` is sim
time). Encoding and decoding use pymavlink's generated ``ardupilotmega`` dialect imported from
``pymavlink.dialects.v20`` directly: that module's ``WIRE_PROTOCOL_VERSION`` is "2.0", so everything
sent is MAVLink 2 without touching ``MAVLINK20`` or mavutil's process-global dialect. MAVLink 1
packets from clients are understood too.

Robustness: garbage bytes, bad CRCs, unknown messages, wrong targets, wrong sequence numbers and
out-of-range fields are ignored or refused (COMMAND_ACK / MISSION_ACK / STATUSTEXT); a handler that
raises is logged and the server goes on serving every client.

Signing (``signing_key``, 32 bytes): every packet received must carry a valid MAVLink 2 signature
with a timestamp newer than the last one seen on its stream (link id, system, component); a new
stream must not be more than a minute behind the server's signing clock. Unsigned, wrongly signed and
replayed packets are dropped (counted in :attr:`SimServer.stats`). Outgoing packets are signed.
The check is done here rather than with pymavlink's receiving-side ``check_signature``: pymavlink
records a stream's timestamp *before* comparing the signature, so one forged packet with a huge
timestamp would lock out that stream's real sender.
"""

from __future__ import annotations

import hashlib
import logging
import math
import selectors
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mav2

from ..errors import InputError, OperationError
from . import streams
from .ftp import FtpServer, pack_params, param_entries
from .mission_store import MissionStore, Outgoing
from .params import INDEX_BY_NAME, ParamTable, param_type

log = logging.getLogger(__name__)

# ArduPlane custom_mode numbers
MODE_MANUAL, MODE_CIRCLE, MODE_STABILIZE, MODE_TRAINING, MODE_ACRO = 0, 1, 2, 3, 4
MODE_FBWA, MODE_FBWB, MODE_CRUISE, MODE_AUTOTUNE = 5, 6, 7, 8
MODE_AUTO, MODE_RTL, MODE_LOITER, MODE_TAKEOFF, MODE_AVOID_ADSB, MODE_GUIDED = 10, 11, 12, 13, 14, 15
_GUIDED_LIKE = {MODE_AUTO, MODE_RTL, MODE_LOITER, MODE_TAKEOFF, MODE_AVOID_ADSB, MODE_GUIDED, MODE_CIRCLE}

M = mav2  # constants
MAV_RESULT_ACCEPTED = M.MAV_RESULT_ACCEPTED
MAV_RESULT_DENIED = M.MAV_RESULT_DENIED
MAV_RESULT_UNSUPPORTED = M.MAV_RESULT_UNSUPPORTED
MAV_RESULT_FAILED = M.MAV_RESULT_FAILED

MODE_INITIALISING = 16
#: Messages built here; the others come from :func:`loiterpath.sim.streams.build`.
_BASIC = frozenset({M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_MISSION_CURRENT, M.MAVLINK_MSG_ID_SYSTEM_TIME,
                    M.MAVLINK_MSG_ID_HOME_POSITION, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, M.MAVLINK_MSG_ID_SYS_STATUS,
                    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_VFR_HUD,
                    M.MAVLINK_MSG_ID_GPS_RAW_INT, M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT})
#: Messages a link streams by default and their default interval (sim seconds): ArduPlane's 1 Hz groups.
DEFAULT_STREAMS: dict[int, float] = dict(streams.DEFAULT_STREAMS)
#: Messages that can be streamed with SET_MESSAGE_INTERVAL or sent once with REQUEST_MESSAGE.
STREAMABLE = streams.SENDABLE
#: Accepted by REQUEST_MESSAGE / SET_MESSAGE_INTERVAL as ArduPlane does, though nothing is sent
#: here (ArduPlane has no camera; AVAILABLE_MODES is not in the dialect the simulator encodes with).
ACCEPTED_NOT_SENT = frozenset({M.MAVLINK_MSG_ID_CAMERA_INFORMATION, 435})
#: ArduPlane's AUTOPILOT_VERSION (measured on the V4.7.0-dev SITL the simulator is compared with).
AUTOPILOT_CAPABILITIES = 62319           # MISSION_FLOAT/INT, COMMAND_INT, PARAM_FLOAT, FTP, attitude and
#                                          global position targets, terrain, fence, rally, compass cal, MAVLink 2
FLIGHT_SW_VERSION = (4 << 24) | (7 << 16) | (0 << 8) | 0   # 4.7.0, type 0 = dev
FLIGHT_CUSTOM_VERSION = b"2598e9d4"     # the ArduPilot commit whose answers are imitated
#: STATUSTEXTs ArduPlane SITL sends while booting (those of its first IMU, barometer and airspeed
#: sensor), at these sim times (s); "{elev}" is home's altitude.
_G = streams.GPS_FOUND_S
BOOT_TEXTS = ((0.2, "Barometer 1 calibration complete"), (0.3, "Airspeed 1 calibration started"),
              (0.5, "ArduPilot Ready"), (0.6, "AHRS: DCM active"), (1.5, "Airspeed 1 calibrated"),
              (_G, "GPS 1: detected u-blox"), (_G + 0.1, "EKF3 IMU0 initialised"),
              (_G + 0.2, "EKF3 IMU0 tilt alignment complete"), (_G + 0.3, "EKF3 IMU0 MAG0 initial yaw alignment complete"),
              (_G + 0.4, "EKF3 IMU0 origin set"), (_G + 0.5, "Field Elevation Set: {elev}m"),
              (_G + 0.6, "EKF3 IMU0 is using GPS"), (streams.READY_S, "AHRS: EKF3 active"))
#: Vehicle texts ArduPlane does not send (its own are "Throttle armed"/"Throttle disarmed", sent
#: here; nothing on a mode change; "No such mode N" for a mode it lacks).
_SILENT_TEXTS = frozenset({"Arming motors", "Disarming motors"})
_SILENT_PREFIXES = ("Mode change to ",)
#: ArduPlane's flight modes (custom_mode) without a quadplane: the others are "No such mode".
ARDUPLANE_MODES = frozenset({0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 12, 13, 14, 15, 24})

SIGNING_EPOCH_UNIX = 1420070400          # 2015-01-01, MAVLink signing timestamps count 10 us from here
SIM_EPOCH_UNIX_US = 1_767_225_600_000_000  # SYSTEM_TIME's clock starts at 2026-01-01T00:00Z (sim)
MAX_UDP_LINKS = 32
MAX_TCP_CLIENTS = 16
MAX_TCP_OUTBUF = 1 << 20
MAX_STEPS_PER_LOOP = 200


def parse_out(spec: str) -> tuple[str, int]:
    """``"udpout:HOST:PORT"`` -> (host, port): where the simulator sends first (loopback only)."""
    try:
        kind, host, port_s = spec.split(":")
        port = int(port_s)
    except ValueError as exc:
        raise InputError(f"--out address must look like udpout:127.0.0.1:14550, got {spec!r}") from exc
    if kind.lower() != "udpout":
        raise InputError(f"--out address kind must be udpout, got {kind!r} (use --listen for udpin and tcp)")
    if host == "localhost":
        host = "127.0.0.1"
    if not host.startswith("127."):
        raise InputError(f"the simulator sends to loopback only (127.0.0.1), got {host!r}")
    if not 1 <= port <= 65535:
        raise InputError(f"--out port must be 1..65535, got {port}")
    return host, port


def parse_listen(spec: str) -> tuple[str, str, int]:
    """``"udpin:HOST:PORT"``/``"udp:..."``/``"tcp:..."``/``"tcpin:..."`` -> (kind, host, port); loopback only."""
    try:
        kind, host, port_s = spec.split(":")
        port = int(port_s)
    except ValueError as exc:
        raise InputError(f"listen address must look like udpin:127.0.0.1:14550 or tcp:127.0.0.1:5760, got {spec!r}") from exc
    kind = kind.lower()
    if kind in ("udpin", "udp"):
        kind = "udp"
    elif kind in ("tcp", "tcpin"):
        kind = "tcp"
    else:
        raise InputError(f"listen address kind must be udpin or tcp, got {kind!r}")
    if host == "localhost":
        host = "127.0.0.1"
    if not host.startswith("127."):
        raise InputError(f"the simulator listens on loopback only (127.0.0.1), got {host!r}")
    if not 0 <= port <= 65535:
        raise InputError(f"port must be 0..65535, got {port}")
    return kind, host, port


def _clamp_int(v: float, lo: int, hi: int) -> int:
    if v is None or not math.isfinite(v):
        return 0
    return int(max(lo, min(hi, int(round(v)))))


class SigningVerifier:
    """MAVLink 2 signature checks on raw received frames (``msg._msgbuf``).

    Accepts a signed frame when its HMAC (SHA-256 of key + frame up to the signature, first 6 bytes)
    matches, and its 48-bit timestamp (10 us units since 2015-01-01) is newer than the last accepted
    one on the same (link id, sysid, compid) stream; a stream not seen before must not be more than
    60 s behind :attr:`timestamp`. Timestamps are recorded only after the signature is verified.
    """

    def __init__(self, key: bytes, now_unix: Optional[float] = None):
        if len(key) != 32:
            raise InputError(f"signing key must be 32 bytes, got {len(key)}")
        self.key = bytes(key)
        now = time.time() if now_unix is None else now_unix
        self.timestamp = int(max(0.0, now - SIGNING_EPOCH_UNIX) * 100_000)
        self.streams: dict[tuple[int, int, int], int] = {}

    def check(self, frame: bytes) -> tuple[bool, str]:
        """(accepted, reason) for one complete frame."""
        if len(frame) < 10 or frame[0] != 0xFD:
            return False, "unsigned"
        if not frame[2] & 0x01:
            return False, "unsigned"
        if len(frame) < 10 + 2 + 13:
            return False, "short"
        body, sig = frame[:-6], frame[-6:]
        link_id = frame[-13]
        ts = int.from_bytes(frame[-12:-6], "little")
        sysid, compid = frame[5], frame[6]
        if hashlib.sha256(self.key + bytes(body)).digest()[:6] != bytes(sig):
            return False, "bad signature"
        key = (link_id, sysid, compid)
        last = self.streams.get(key)
        if last is not None:
            if ts <= last:
                return False, "replayed timestamp"
        elif ts + 60 * 100_000 < self.timestamp:
            return False, "stale new stream"
        self.streams[key] = ts
        self.timestamp = max(self.timestamp, ts)
        return True, "ok"


class _Link:
    """One client: its MAVLink encoder/parser, streams and output path."""

    def __init__(self, server: "SimServer", name: str, sender: Callable[[bytes], None], now_s: float,
                 persistent: bool = False):
        self.name = name
        self.persistent = persistent     # an --out link: never dropped for refused sends
        self.sender = sender
        self.server = server
        self.enc = mav2.MAVLink(None, srcSystem=server.sysid, srcComponent=server.compid)
        self.parser = mav2.MAVLink(None)
        self.parser.robust_parsing = True
        if server.signing is not None:
            self.enc.signing.secret_key = server.signing.key
            self.enc.signing.sign_outgoing = True
            self.enc.signing.link_id = 0
            self.enc.signing.timestamp = server.signing.timestamp
        self.intervals: dict[int, float] = dict(DEFAULT_STREAMS)
        self.next_due: dict[int, float] = {k: now_s for k in self.intervals}
        self.next_timesync = now_s + streams.TIMESYNC_INTERVAL_S
        self.next_min_due = now_s
        self.param_queue: list[int] = []
        self.last_rx_wall = time.monotonic()
        self.errors = 0
        self.alive = True
        # with signing required, a link gets telemetry only once it has sent a correctly signed packet
        self.authenticated = server.signing is None

    def send(self, msg: Any) -> None:
        if not (self.alive and self.authenticated):
            return
        try:
            if self.server.signing is not None:
                self.enc.signing.timestamp = max(self.enc.signing.timestamp, self.server.signing.timestamp)
            buf = msg.pack(self.enc)
            self.enc.seq = (self.enc.seq + 1) % 256
            self.sender(buf)
            self.server.stats["sent"] += 1
        except (OSError, struct.error, TypeError, ValueError) as exc:
            self.errors += 1
            log.debug("send to %s failed: %s", self.name, exc)
            if isinstance(exc, ConnectionRefusedError) and self.errors > 20 and not self.persistent:
                self.alive = False


@dataclass
class _TcpClient:
    sock: socket.socket
    link: _Link
    outbuf: bytearray = field(default_factory=bytearray)


class SimServer:
    """An ArduPlane-like MAVLink 2 server around one simulated vehicle (see the module docstring).

    ``listen``: one or more ``"udpin:127.0.0.1:PORT"`` / ``"tcp:127.0.0.1:PORT"`` (port 0 = a free
    one; see :attr:`endpoints`). ``speedup``: sim seconds per wall second. ``physics_dt_s``: fixed
    physics step (sim seconds). ``mission_capacity``: items the mission holds, home included (over it:
    ``NO_SPACE``). ``signing_key``: 32 bytes to require MAVLink 2 signing, or None. ``out``:
    ``"udpout:127.0.0.1:PORT"`` addresses the simulator sends to from the start (heartbeats and
    streams, as ArduPilot SITL's and MAVProxy's ``--out`` do), answering whatever comes back.
    Thread safety: hold :attr:`lock` to touch the vehicle from another thread.
    """

    def __init__(self, vehicle: Any, listen: str | Sequence[str] = "udpin:127.0.0.1:0", *, speedup: float = 20.0,
                 physics_dt_s: float = 0.02, sysid: int = 1, compid: int = 1, mission_capacity: int = 650,
                 signing_key: Optional[bytes] = None, out: Sequence[str] = ()):
        if not (math.isfinite(speedup) and speedup > 0):
            raise InputError(f"speedup must be a positive number, got {speedup}")
        if not (math.isfinite(physics_dt_s) and 0 < physics_dt_s <= 1.0):
            raise InputError(f"physics_dt_s must be in (0, 1], got {physics_dt_s}")
        specs = [listen] if isinstance(listen, str) else list(listen)
        outs = [out] if isinstance(out, str) else list(out)
        if not specs and not outs:
            raise InputError("give at least one listen or out address")
        self._specs = [parse_listen(s) for s in specs]
        self._outs = [parse_out(s) for s in outs]
        self.vehicle = vehicle
        self.speedup = float(speedup)
        self.dt = float(physics_dt_s)
        self.sysid, self.compid = int(sysid), int(compid)
        self.signing = SigningVerifier(signing_key) if signing_key is not None else None
        self.lock = threading.RLock()
        self.stats: dict[str, int] = {"received": 0, "sent": 0, "bad_data": 0, "rejected_signing": 0,
                                      "handler_errors": 0, "ignored": 0}
        self.mission = MissionStore(lambda: tuple(self.vehicle.home), capacity=mission_capacity,
                                    mission_running=lambda: int(self.vehicle.mode) == MODE_AUTO and
                                    bool(self.vehicle.armed),
                                    current_seq=lambda: int(self.vehicle.current_seq))
        self._mission_version = -1
        self._sel: Optional[selectors.BaseSelector] = None
        self._udp: list[socket.socket] = []
        self._tcp_listen: list[socket.socket] = []
        self._udp_links: dict[tuple[socket.socket, Any], _Link] = {}
        self._tcp_clients: dict[socket.socket, _TcpClient] = {}
        self.endpoints: list[tuple[str, str, int]] = []
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self._started = threading.Event()
        self._error: Optional[BaseException] = None
        self._last_frozen_hb = 0.0
        self.params = ParamTable(vehicle.params)
        self.ftp = FtpServer(lambda: pack_params(param_entries(self.params)))
        self.battery = streams.Battery(capacity_mah=self.params.get("BATT_CAPACITY")
                                       if "BATT_CAPACITY" in self.params else 3300.0)
        self._boot_texts = [t for t in BOOT_TEXTS if t[0] >= self.sim_time_s]
        self._next_home_s = self.sim_time_s + streams.HOME_INTERVAL_DISARMED_S
        self._out_socks: list[socket.socket] = []
        self._state_cache: Any = None
        self._battery_dt = 0.0
        self._sync_mission()

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> "SimServer":
        """Open the sockets and start the thread; returns self."""
        if self._thread is not None:
            return self
        self._sel = selectors.DefaultSelector()
        try:
            for kind, host, port in self._specs:
                if kind == "udp":
                    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                    s.bind((host, port))
                    s.setblocking(False)
                    self._udp.append(s)
                    self._sel.register(s, selectors.EVENT_READ, ("udp", s))
                else:
                    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                    s.bind((host, port))
                    s.listen(8)
                    s.setblocking(False)
                    self._tcp_listen.append(s)
                    self._sel.register(s, selectors.EVENT_READ, ("listen", s))
                self.endpoints.append((kind, host, s.getsockname()[1]))
            for host, port in self._outs:
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                s.bind(("127.0.0.1", 0))
                s.setblocking(False)
                self._out_socks.append(s)
                self._udp.append(s)
                self._sel.register(s, selectors.EVENT_READ, ("udp", s))
                link = _Link(self, f"udpout:{host}:{port}", (lambda b, s=s, a=(host, port): s.sendto(b, a)),
                             self.sim_time_s, persistent=True)
                self._udp_links[(s, (host, port))] = link
        except OSError as exc:
            self._close_all()
            raise OperationError(f"cannot listen on {self._specs}: {exc}") from exc
        self._thread = threading.Thread(target=self._run, name="loiterpath-sim", daemon=True)
        self._thread.start()
        return self

    @property
    def connection_strings(self) -> list[str]:
        """pymavlink connection strings for the endpoints: ``udpout:127.0.0.1:P`` / ``tcp:127.0.0.1:P``."""
        return [("udpout" if k == "udp" else "tcp") + f":{h}:{p}" for k, h, p in self.endpoints]

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the thread and close every socket (idempotent)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
        self._thread = None
        self._close_all()

    def _close_all(self) -> None:
        for s in [*self._udp, *self._tcp_listen, *self._tcp_clients]:
            try:
                s.close()
            except OSError:
                pass
        self._udp, self._tcp_listen = [], []
        self._tcp_clients.clear()
        self._udp_links.clear()
        if self._sel is not None:
            try:
                self._sel.close()
            except (OSError, ValueError):
                pass
            self._sel = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def error(self) -> Optional[BaseException]:
        """The exception that stopped the physics (the flight model raised), if any; the server then
        keeps answering with HEARTBEAT system_status CRITICAL and a STATUSTEXT saying why."""
        return self._error

    @property
    def sim_time_s(self) -> float:
        return float(self.vehicle.time_s)

    @property
    def links(self) -> list[_Link]:
        return [*self._udp_links.values(), *(c.link for c in self._tcp_clients.values())]

    # ------------------------------------------------------------------ main loop
    def _run(self) -> None:
        wall0 = time.monotonic()
        sim0 = self.sim_time_s
        steps_done = 0
        try:
            while not self._stop.is_set():
                target = sim0 + (time.monotonic() - wall0) * self.speedup
                next_step_sim = sim0 + (steps_done + 1) * self.dt
                wait = max(0.0, min(0.05, (next_step_sim - target) / self.speedup))
                sel = self._sel
                if sel is None:
                    break
                for key, ev in sel.select(timeout=wait):
                    self._on_event(key.data, ev)
                with self.lock:
                    if self._error is not None:
                        self._frozen_heartbeat()
                        self._pump_params()
                        continue
                    n = 0
                    target = sim0 + (time.monotonic() - wall0) * self.speedup
                    while sim0 + (steps_done + 1) * self.dt <= target + 1e-9 and n < MAX_STEPS_PER_LOOP:
                        try:
                            events = self.vehicle.step(self.dt)
                        except Exception as exc:  # noqa: BLE001 - the flight model failed: freeze it
                            log.exception("the simulated vehicle failed; physics stopped")
                            self._error = exc
                            self._broadcast_text(M.MAV_SEVERITY_CRITICAL, f"Simulator failure: {exc}"[:150])
                            break
                        steps_done += 1
                        n += 1
                        self._after_step(events or [])
                    if n >= MAX_STEPS_PER_LOOP:      # falling behind: run slower than asked, never spiral
                        wall0 = time.monotonic()
                        sim0 = sim0 + steps_done * self.dt
                        steps_done = 0
                    self._pump_params()
        except BaseException as exc:  # noqa: BLE001 - recorded for the owner, thread ends
            log.exception("simulator thread stopped")
            self._error = exc

    def _frozen_heartbeat(self) -> None:
        """After a flight-model failure: keep answering, and say so once a (wall) second."""
        now = time.monotonic()
        if now - self._last_frozen_hb < 1.0:
            return
        self._last_frozen_hb = now
        hb = self._build(M.MAVLINK_MSG_ID_HEARTBEAT)
        hb.system_status = M.MAV_STATE_CRITICAL
        self._broadcast(hb)
        self._broadcast_text(M.MAV_SEVERITY_CRITICAL, f"Simulator failure: {self._error}"[:150])

    def _state(self) -> Any:
        """The vehicle's state, computed once per physics step for all the messages built from it."""
        if self._state_cache is None:
            self._state_cache = self.vehicle.state()
        return self._state_cache

    def _flying(self) -> bool:
        return bool(self.vehicle.armed) and not bool(getattr(self._state(), "on_ground", False))

    def _after_step(self, events: Sequence[Any]) -> None:
        self._state_cache = None
        now = self.sim_time_s
        self._battery_dt += self.dt
        if self._battery_dt >= 0.2:        # the battery needs no 50 Hz
            self.battery.step(self._battery_dt, float(getattr(self._state(), "throttle_pct", 0.0)),
                              bool(self.vehicle.armed))
            self._battery_dt = 0.0
        self._send_out(self.mission.update(now))
        for ev in events:
            self._on_vehicle_event(ev)
        self._sync_mission()
        while self._boot_texts and now >= self._boot_texts[0][0]:
            text = self._boot_texts.pop(0)[1].format(elev=int(round(self.vehicle.home[2])))
            self._broadcast_text(M.MAV_SEVERITY_INFO, text)
        if now >= self._next_home_s:
            # a disarmed ArduPlane re-sets home every few seconds and sends it each time
            self._next_home_s = now + streams.HOME_INTERVAL_DISARMED_S
            if not self.vehicle.armed:
                self._broadcast(self._build(M.MAVLINK_MSG_ID_HOME_POSITION))
                self._broadcast(self._build(M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN))
        for link in self.links:
            if now + 1e-9 >= link.next_timesync:
                link.next_timesync = now + streams.TIMESYNC_INTERVAL_S
                link.send(mav2.MAVLink_timesync_message(0, self._time_ns()))
            if now + 1e-9 < link.next_min_due:
                continue
            next_min = math.inf
            for mid, interval in link.intervals.items():
                if interval <= 0:
                    continue
                due = link.next_due.get(mid, now)
                if now + 1e-9 >= due:
                    # keep a steady cadence; after a long gap restart from now
                    due = due + interval if now - due < interval else now + interval
                    link.next_due[mid] = due
                    msg = self._build(mid)
                    if msg is not None:
                        link.send(msg)
                next_min = min(next_min, due)
            link.next_min_due = next_min

    def _on_vehicle_event(self, ev: Any) -> None:
        kind = getattr(ev, "kind", "")
        seq = getattr(ev, "seq", None)
        text = getattr(ev, "text", None)
        sev = getattr(ev, "severity", None)
        if kind == "reached" and seq is not None:
            self._broadcast(mav2.MAVLink_mission_item_reached_message(_clamp_int(seq, 0, 65535)))
        elif kind == "current":
            self._broadcast(self._build(M.MAVLINK_MSG_ID_MISSION_CURRENT))
        elif kind == "mode":
            self._broadcast(self._build(M.MAVLINK_MSG_ID_HEARTBEAT))
            return                  # ArduPlane announces a mode change by HEARTBEAT only
        if text and str(text) not in _SILENT_TEXTS and not str(text).startswith(_SILENT_PREFIXES):
            self._broadcast_text(int(sev) if sev is not None else M.MAV_SEVERITY_INFO, str(text))

    def _sync_mission(self) -> None:
        """Hand the stored mission to the vehicle when it changed and no upload is in progress.

        The store is non-atomic (a download during or after a failed upload shows the mix), but the
        vehicle is given the mission once per upload (when it completes, fails or times out) rather
        than item by item: ArduPlane does not restart the active command when its storage changes.
        """
        if self.mission.receiving():
            return
        if self.mission.version != self._mission_version:
            self._mission_version = self.mission.version
            self.vehicle.load_mission(self.mission.items())

    # ------------------------------------------------------------------ sockets
    def _on_event(self, data: tuple, ev: int) -> None:
        kind, sock = data
        if kind == "udp":
            for _ in range(256):
                try:
                    buf, addr = sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
                link = self._udp_links.get((sock, addr))
                if link is None:
                    evictable = [k for k, lk in self._udp_links.items() if not lk.persistent]
                    if len(self._udp_links) >= MAX_UDP_LINKS and evictable:
                        oldest = min(evictable, key=lambda k: self._udp_links[k].last_rx_wall)
                        del self._udp_links[oldest]
                    link = _Link(self, f"udp:{addr[0]}:{addr[1]}",
                                 (lambda b, s=sock, a=addr: s.sendto(b, a)), self.sim_time_s)
                    self._udp_links[(sock, addr)] = link
                link.alive = True
                link.errors = 0
                self._on_bytes(link, buf)
        elif kind == "listen":
            for _ in range(8):
                try:
                    conn, addr = sock.accept()
                except (BlockingIOError, InterruptedError, OSError):
                    break
                if len(self._tcp_clients) >= MAX_TCP_CLIENTS:
                    conn.close()
                    continue
                conn.setblocking(False)
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                client = _TcpClient(conn, None)  # type: ignore[arg-type]
                client.link = _Link(self, f"tcp:{addr[0]}:{addr[1]}", lambda b, c=client: self._tcp_send(c, b),
                                    self.sim_time_s)
                self._tcp_clients[conn] = client
                assert self._sel is not None
                self._sel.register(conn, selectors.EVENT_READ, ("tcp", conn))
        elif kind == "tcp":
            client = self._tcp_clients.get(sock)
            if client is None:
                return
            if ev & selectors.EVENT_WRITE:
                self._tcp_flush(client)
            if ev & selectors.EVENT_READ:
                try:
                    buf = sock.recv(65536)
                except (BlockingIOError, InterruptedError):
                    return
                except OSError:
                    buf = b""
                if not buf:
                    self._tcp_drop(client)
                    return
                self._on_bytes(client.link, buf)

    def _tcp_send(self, client: _TcpClient, data: bytes) -> None:
        if len(client.outbuf) + len(data) > MAX_TCP_OUTBUF:
            return                        # a client that does not read loses messages, not the server
        was_empty = not client.outbuf
        client.outbuf += data
        if was_empty:
            self._tcp_flush(client)

    def _tcp_flush(self, client: _TcpClient) -> None:
        if client.sock not in self._tcp_clients or self._sel is None:
            return
        try:
            n = client.sock.send(client.outbuf)
            del client.outbuf[:n]
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:
            self._tcp_drop(client)
            return
        mask = selectors.EVENT_READ | (selectors.EVENT_WRITE if client.outbuf else 0)
        try:
            self._sel.modify(client.sock, mask, ("tcp", client.sock))
        except (KeyError, ValueError, OSError):
            pass

    def _tcp_drop(self, client: _TcpClient) -> None:
        client.link.alive = False
        self._tcp_clients.pop(client.sock, None)
        if self._sel is not None:
            try:
                self._sel.unregister(client.sock)
            except (KeyError, ValueError):
                pass
        try:
            client.sock.close()
        except OSError:
            pass

    def _on_bytes(self, link: _Link, buf: bytes) -> None:
        link.last_rx_wall = time.monotonic()
        try:
            msgs = link.parser.parse_buffer(buf) or []
        except Exception as exc:  # noqa: BLE001 - pymavlink may raise on odd input
            log.debug("parse error on %s: %s", link.name, exc)
            self.stats["bad_data"] += 1
            link.parser = mav2.MAVLink(None)
            link.parser.robust_parsing = True
            return
        for m in msgs:
            name = m.get_type()
            if name in ("BAD_DATA", "UNKNOWN"):
                self.stats["bad_data"] += 1
                continue
            if self.signing is not None:
                ok, why = self.signing.check(bytes(getattr(m, "_msgbuf", b"")))
                if not ok:
                    self.stats["rejected_signing"] += 1
                    log.debug("dropped %s from %s: %s", name, link.name, why)
                    continue
                link.authenticated = True
            self.stats["received"] += 1
            with self.lock:
                try:
                    self._dispatch(link, name, m)
                except Exception as exc:  # noqa: BLE001 - never let one client stop the server
                    self.stats["handler_errors"] += 1
                    log.warning("error handling %s from %s: %s", name, link.name, exc, exc_info=True)
                    self._text(link, M.MAV_SEVERITY_WARNING, f"Bad {name}"[:50])

    # ------------------------------------------------------------------ output helpers
    def _broadcast(self, msg: Any) -> None:
        if msg is None:
            return
        for link in self.links:
            link.send(msg)

    def _statustext_msgs(self, severity: int, text: str) -> list[Any]:
        raw = text.encode("ascii", "replace")
        chunks = [raw[i:i + 50] for i in range(0, max(1, len(raw)), 50)] or [b""]
        if len(chunks) == 1:
            return [mav2.MAVLink_statustext_message(_clamp_int(severity, 0, 7), chunks[0], 0, 0)]
        ident = (hash(text) & 0xFFFF) or 1
        return [mav2.MAVLink_statustext_message(_clamp_int(severity, 0, 7), c, ident, i)
                for i, c in enumerate(chunks[:255])]

    def _text(self, link: _Link, severity: int, text: str) -> None:
        for m in self._statustext_msgs(severity, text):
            link.send(m)

    def _broadcast_text(self, severity: int, text: str) -> None:
        for m in self._statustext_msgs(severity, text):
            self._broadcast(m)

    def _ack(self, link: _Link, command: int, result: int, src: Any) -> None:
        link.send(mav2.MAVLink_command_ack_message(
            _clamp_int(command, 0, 65535), result, 0, 0,
            _clamp_int(src.get_srcSystem(), 0, 255), _clamp_int(src.get_srcComponent(), 0, 255)))

    def _send_out(self, outs: Sequence[Outgoing]) -> None:
        for o in outs:
            link = o.link
            if not isinstance(link, _Link):
                continue
            if o.name == "STATUSTEXT":
                self._text(link, o.fields["severity"], o.fields["text"])
                continue
            msg = self._mission_msg(o)
            if msg is not None:
                link.send(msg)

    @staticmethod
    def _mission_msg(o: Outgoing) -> Any:
        f = o.fields
        ts, tc = _clamp_int(f.get("target_system", 0), 0, 255), _clamp_int(f.get("target_component", 0), 0, 255)
        mt = _clamp_int(f.get("mission_type", 0), 0, 255)
        if o.name == "MISSION_ACK":
            return mav2.MAVLink_mission_ack_message(ts, tc, f["type"], mt)
        if o.name == "MISSION_COUNT":
            return mav2.MAVLink_mission_count_message(ts, tc, _clamp_int(f["count"], 0, 65535), mt)
        if o.name == "MISSION_REQUEST":
            return mav2.MAVLink_mission_request_message(ts, tc, _clamp_int(f["seq"], 0, 65535), mt)
        if o.name in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            args = (ts, tc, _clamp_int(f["seq"], 0, 65535), f["frame"], f["command"], f["current"],
                    f["autocontinue"], f["param1"], f["param2"], f["param3"], f["param4"])
            if o.name == "MISSION_ITEM_INT":
                return mav2.MAVLink_mission_item_int_message(*args, int(f["x"]), int(f["y"]), float(f["z"]), mt)
            return mav2.MAVLink_mission_item_message(*args, float(f["x"]), float(f["y"]), float(f["z"]), mt)
        return None

    # ------------------------------------------------------------------ telemetry
    def _time_boot_ms(self) -> int:
        return int(self.sim_time_s * 1000.0) & 0xFFFFFFFF

    def _time_ns(self) -> int:
        return int(self.sim_time_s * 1e9)

    def _initialising(self) -> bool:
        return self.sim_time_s < streams.BOOT_INITIALISING_S and not self.vehicle.armed

    def _base_mode(self) -> int:
        """As measured on ArduPlane: CUSTOM | STABILIZE always (MANUAL too), MANUAL_INPUT except
        while initialising, GUIDED in the navigating modes, SAFETY_ARMED when armed."""
        if self._initialising():
            return M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        mode = int(self.vehicle.mode)
        bm = (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED |
              M.MAV_MODE_FLAG_STABILIZE_ENABLED)
        if mode in _GUIDED_LIKE:
            bm |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.vehicle.armed:
            bm |= M.MAV_MODE_FLAG_SAFETY_ARMED
        return bm

    def _mission_current_msg(self, seq: Optional[int] = None) -> Any:
        n = self.mission.count()
        total = max(0, n - 1)
        cur = int(self.vehicle.current_seq) if seq is None else int(seq)
        mode = int(self.vehicle.mode)
        if total == 0:
            state = M.MISSION_STATE_NO_MISSION
        elif mode == MODE_AUTO:
            state = M.MISSION_STATE_ACTIVE
        elif cur > 1:
            state = M.MISSION_STATE_PAUSED
        else:
            state = M.MISSION_STATE_NOT_STARTED
        return mav2.MAVLink_mission_current_message(_clamp_int(cur, 0, 65535), _clamp_int(total, 0, 65535),
                                                     state, 1 if mode == MODE_AUTO else 0)

    def _build(self, mid: int) -> Any:
        v = self.vehicle
        if mid == M.MAVLINK_MSG_ID_HEARTBEAT:
            if self._initialising():
                return mav2.MAVLink_heartbeat_message(M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                      self._base_mode(), MODE_INITIALISING,
                                                      M.MAV_STATE_CALIBRATING, 3)
            # ArduPlane: ACTIVE only while flying; armed on the ground is STANDBY
            return mav2.MAVLink_heartbeat_message(
                M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA, self._base_mode(),
                _clamp_int(v.mode, 0, 2**32 - 1),
                M.MAV_STATE_ACTIVE if self._flying() else M.MAV_STATE_STANDBY, 3)
        if mid == M.MAVLINK_MSG_ID_MISSION_CURRENT:
            return self._mission_current_msg()
        if mid == M.MAVLINK_MSG_ID_SYSTEM_TIME:
            return mav2.MAVLink_system_time_message(SIM_EPOCH_UNIX_US + int(self.sim_time_s * 1e6),
                                                    self._time_boot_ms())
        if mid == M.MAVLINK_MSG_ID_HOME_POSITION:
            lat, lon, alt = v.home
            return mav2.MAVLink_home_position_message(
                _clamp_int(lat * 1e7, -2**31, 2**31 - 1), _clamp_int(lon * 1e7, -2**31, 2**31 - 1),
                _clamp_int(alt * 1000, -2**31, 2**31 - 1), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
                int(self.sim_time_s * 1e6))
        if mid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return mav2.MAVLink_autopilot_version_message(AUTOPILOT_CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0,
                                                          list(FLIGHT_CUSTOM_VERSION), [0] * 8, [0] * 8, 0, 0, 0,
                                                          [0] * 18)
        if mid == M.MAVLINK_MSG_ID_SYS_STATUS:
            present, enabled, health = streams.sensor_bits(self.sim_time_s, bool(v.armed), self._flying(),
                                                           int(v.mode))
            b = self.battery
            return mav2.MAVLink_sys_status_message(present, enabled, health, 200, _clamp_int(b.voltage_v * 1000, 0, 65535),
                                                   _clamp_int(b.current_a * 100, -1, 32767), b.remaining_pct,
                                                   0, 0, 0, 0, 0, 0, 0, 0, 0)
        if mid == M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT and int(v.mode) == MODE_MANUAL:
            return None                     # ArduPlane sends none in MANUAL
        if mid in streams.ID.values() and mid not in _BASIC:
            return streams.build(self, mid)
        s = self._state()
        tb = self._time_boot_ms()
        i32 = (-2**31, 2**31 - 1)
        if mid == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            return mav2.MAVLink_global_position_int_message(
                tb, _clamp_int(s.lat * 1e7, *i32), _clamp_int(s.lon * 1e7, *i32), _clamp_int(s.alt_amsl_m * 1000, *i32),
                _clamp_int(s.rel_alt_m * 1000, *i32), _clamp_int(s.vn * 100, -32768, 32767),
                _clamp_int(s.ve * 100, -32768, 32767), _clamp_int(s.vd * 100, -32768, 32767),
                _clamp_int((s.heading_deg % 360.0) * 100, 0, 35999))
        if mid == M.MAVLINK_MSG_ID_ATTITUDE:
            return mav2.MAVLink_attitude_message(tb, float(s.roll), float(s.pitch), float(s.yaw), 0.0, 0.0, 0.0)
        if mid == M.MAVLINK_MSG_ID_VFR_HUD:
            return mav2.MAVLink_vfr_hud_message(float(s.airspeed_ms), float(s.groundspeed_ms),
                                                _clamp_int(s.heading_deg % 360.0, 0, 359),
                                                _clamp_int(s.throttle_pct, 0, 100), float(s.alt_amsl_m),
                                                float(s.climb_ms))
        if mid == M.MAVLINK_MSG_ID_GPS_RAW_INT:
            cog = math.degrees(math.atan2(s.ve, s.vn)) % 360.0
            return mav2.MAVLink_gps_raw_int_message(
                int(self.sim_time_s * 1e6), M.GPS_FIX_TYPE_3D_FIX, _clamp_int(s.gps_lat * 1e7, *i32),
                _clamp_int(s.gps_lon * 1e7, *i32), _clamp_int(s.alt_amsl_m * 1000, *i32), 100, 100,
                _clamp_int(s.groundspeed_ms * 100, 0, 65534), _clamp_int(cog * 100, 0, 35999), 10,
                0, 0, 0, 0, 0, 0)
        if mid == M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT:
            return mav2.MAVLink_nav_controller_output_message(
                float(s.nav_roll_deg), float(s.nav_pitch_deg), _clamp_int(s.nav_bearing_deg, -32768, 32767),
                _clamp_int(s.target_bearing_deg, -32768, 32767), _clamp_int(s.wp_dist_m, 0, 65535),
                float(s.alt_error_m), float(s.aspd_error_ms), float(s.xtrack_m))
        return None

    # ------------------------------------------------------------------ params
    def _param_names(self) -> list[str]:
        return self.params.names()

    def _param_msg(self, name: str, index: int, count: int) -> Any:
        return mav2.MAVLink_param_value_message(name.encode("ascii", "replace")[:16], self.params.get(name),
                                                param_type(name), count, index)

    def _pump_params(self) -> None:
        names = None
        for link in self.links:
            if not link.param_queue:
                continue
            names = names or self._param_names()
            batch, link.param_queue = link.param_queue[:40], link.param_queue[40:]
            for i in batch:
                if 0 <= i < len(names):
                    link.send(self._param_msg(names[i], i, len(names)))

    # ------------------------------------------------------------------ dispatch
    def _for_us(self, m: Any) -> bool:
        ts = getattr(m, "target_system", None)
        tc = getattr(m, "target_component", None)
        if ts is not None and ts not in (0, self.sysid):
            return False
        if tc is not None and tc not in (0, self.compid):
            return False
        return True

    def _dispatch(self, link: _Link, name: str, m: Any) -> None:
        if name == "TIMESYNC":
            if int(m.tc1) == 0:             # a request: answer with our clock (ns), echoing ts1
                link.send(mav2.MAVLink_timesync_message(self._time_ns(), int(m.ts1)))
            return
        if name in ("HEARTBEAT", "RADIO_STATUS", "SYSTEM_TIME", "STATUSTEXT"):
            return
        if not self._for_us(m):
            self.stats["ignored"] += 1
            return
        sysid, compid = m.get_srcSystem(), m.get_srcComponent()
        now = self.sim_time_s
        if name.startswith("MISSION_") and name not in ("MISSION_SET_CURRENT", "MISSION_ACK", "MISSION_CURRENT"):
            if name in ("MISSION_ITEM", "MISSION_ITEM_INT") and int(m.current) in (2, 3) and int(m.mission_type) == 0:
                if int(m.current) == 2:
                    self._guided_item(link, name, m, sysid, compid)
                else:                       # change-altitude request: not simulated
                    link.send(mav2.MAVLink_mission_ack_message(sysid, compid, M.MAV_MISSION_UNSUPPORTED, 0))
                return
            self._send_out(self.mission.handle(link, name, m, sysid, compid, now))
            self._sync_mission()
            return
        if name == "MISSION_SET_CURRENT":
            seq = int(m.seq)
            if self.mission.set_current_allowed(seq) and self.vehicle.set_current(max(1, seq)):
                link.send(self._mission_current_msg(seq))
            return
        if name in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(link, name, m)
            return
        if name == "SET_MODE":
            # ArduPlane 4.7 answers the SET_MODE message with no COMMAND_ACK (measured): only the
            # HEARTBEAT shows the change, or a text says why not
            if int(m.base_mode) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                self._change_mode(link, int(m.custom_mode))
            return
        if name == "FILE_TRANSFER_PROTOCOL":
            # MAVLink FTP: the parameter file, as ArduPlane serves it (MAVProxy asks for it first)
            for payload in self.ftp.handle(bytes(m.payload)):
                link.send(mav2.MAVLink_file_transfer_protocol_message(0, _clamp_int(sysid, 0, 255),
                                                                      _clamp_int(compid, 0, 255), list(payload)))
            return
        if name == "REQUEST_DATA_STREAM":
            self._request_data_stream(link, m)
            return
        if name == "PARAM_REQUEST_LIST":
            link.param_queue = list(range(len(self.params)))
            return
        if name == "PARAM_REQUEST_READ":
            # ArduPlane: by index -> that index; by name -> index 65535; unknown -> no answer at all
            names = self._param_names()
            pid = m.param_id if isinstance(m.param_id, str) else bytes(m.param_id).decode("ascii", "replace")
            pid = pid.rstrip("\x00")
            idx = int(m.param_index)
            if idx >= 0:
                if idx < len(names):
                    link.send(self._param_msg(names[idx], idx, len(names)))
            elif pid in self.params:
                link.send(self._param_msg(pid, INDEX_BY_NAME, len(names)))
            return
        if name == "PARAM_SET":
            self._param_set(link, m)
            return
        if name == "SETUP_SIGNING":
            self._setup_signing(link, m)
            return
        self.stats["ignored"] += 1

    def _setup_signing(self, link: _Link, m: Any) -> None:
        """SETUP_SIGNING: install (or, all zeros, remove) the key every link must sign with.

        Refused while armed, as ArduPilot does. Afterwards every link must send a correctly signed
        packet before it is answered again, and everything sent is signed.
        """
        if self.vehicle.armed:
            self._text(link, M.MAV_SEVERITY_WARNING, "ERROR: Won't setup signing when armed")
            return
        key = bytes(m.secret_key) if not isinstance(m.secret_key, bytes) else m.secret_key
        key = key.ljust(32, b"\0")[:32]
        if not any(key) and int(m.initial_timestamp) == 0:
            self.signing = None
            for lk in self.links:
                lk.authenticated = True
                lk.enc.signing.secret_key = None
                lk.enc.signing.sign_outgoing = False
            return
        verifier = SigningVerifier(key)
        verifier.timestamp = max(verifier.timestamp, int(m.initial_timestamp))
        self.signing = verifier
        for lk in self.links:
            lk.authenticated = False
            lk.enc.signing.secret_key = key
            lk.enc.signing.sign_outgoing = True
            lk.enc.signing.link_id = 0
            lk.enc.signing.timestamp = verifier.timestamp

    def _param_set(self, link: _Link, m: Any) -> None:
        """Stored as the parameter's own type (whatever ``param_type`` says), echoed to every link;
        an unknown name or a value that is not finite is ignored without an answer, as ArduPlane does."""
        pid = m.param_id if isinstance(m.param_id, str) else bytes(m.param_id).decode("ascii", "replace")
        pid = pid.rstrip("\x00")
        if self.params.set(pid, float(m.param_value)) is None:
            log.debug("PARAM_SET %s ignored", pid)
            return
        names = self._param_names()
        self._broadcast(self._param_msg(pid, names.index(pid), len(names)))

    def _request_data_stream(self, link: _Link, m: Any) -> None:
        """REQUEST_DATA_STREAM (MAVProxy, Mission Planner): a whole ArduPlane stream group at
        ``req_message_rate`` Hz on this link; rate 0 or ``start_stop`` 0 stops it. No answer."""
        sid, rate, start = int(m.req_stream_id), int(m.req_message_rate), int(m.start_stop)
        groups = list(streams.STREAM_GROUPS) if sid == M.MAV_DATA_STREAM_ALL else [sid]
        interval = 1.0 / rate if (rate > 0 and start) else 0.0
        now = self.sim_time_s
        for g in groups:
            for mid in streams.STREAM_GROUPS.get(g, ()):
                link.intervals[mid] = interval
                link.next_due[mid] = now + interval if interval > 0 else now
        link.next_min_due = now

    def _change_mode(self, link: _Link, mode: int) -> int:
        """A ground station's mode change: ACCEPTED, or FAILED with ArduPlane's text for a mode it
        does not have ("No such mode 99"; a mode it has that the simulator lacks says so)."""
        if self._set_mode(mode):
            return MAV_RESULT_ACCEPTED
        if mode in ARDUPLANE_MODES:
            self._text(link, M.MAV_SEVERITY_WARNING, f"Mode {mode} not simulated")
        else:
            self._text(link, M.MAV_SEVERITY_WARNING, f"No such mode {mode}")
        return MAV_RESULT_FAILED

    def _set_mode(self, mode: int) -> bool:
        if not 0 <= mode < 256:
            return False
        return bool(self.vehicle.set_mode(mode))

    def _guided_item(self, link: _Link, name: str, m: Any, sysid: int, compid: int) -> None:
        if name == "MISSION_ITEM":
            lat, lon = float(m.x), float(m.y)
        else:
            lat, lon = int(m.x) / 1e7, int(m.y) / 1e7
        ok = (int(self.vehicle.mode) == MODE_GUIDED and all(map(math.isfinite, (lat, lon, float(m.z))))
              and abs(lat) <= 90 and abs(lon) <= 180)
        if ok:
            radius = abs(float(m.param3)) if math.isfinite(float(m.param3)) and abs(float(m.param3)) > 1 else None
            self.vehicle.set_guided_target(lat, lon, float(m.z), radius)
        link.send(mav2.MAVLink_mission_ack_message(sysid, compid, 0 if ok else 1, 0))

    def _command(self, link: _Link, name: str, m: Any) -> None:
        cmd = int(m.command)
        p = [float(m.param1), float(m.param2), float(m.param3), float(m.param4)]
        if name == "COMMAND_INT":
            p5, p6, p7 = int(m.x), int(m.y), float(m.z)
        else:
            p5, p6, p7 = float(m.param5), float(m.param6), float(m.param7)
        result = MAV_RESULT_UNSUPPORTED
        v = self.vehicle
        if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            was_armed = bool(v.armed)
            if p[0] == 1.0:
                ok, why = v.arm()
                result = MAV_RESULT_ACCEPTED if ok else MAV_RESULT_FAILED
                if not ok:
                    self._text(link, M.MAV_SEVERITY_CRITICAL, why or "Arm: refused")
                elif not was_armed:
                    self._broadcast_text(M.MAV_SEVERITY_INFO, "Throttle armed")
            elif p[0] == 0.0:
                ok, why = v.disarm()        # refused in the air, without a text (as ArduPlane)
                result = MAV_RESULT_ACCEPTED if ok else MAV_RESULT_FAILED
                if ok and was_armed:
                    self._broadcast_text(M.MAV_SEVERITY_INFO, "Throttle disarmed")
        elif cmd == M.MAV_CMD_DO_SET_MODE:
            if math.isfinite(p[0]) and math.isfinite(p[1]):
                if int(p[0]) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                    result = self._change_mode(link, int(p[1]))
                else:
                    result = M.MAV_RESULT_DENIED       # ArduPlane: only custom modes
        elif cmd == M.MAV_CMD_MISSION_START:
            result = MAV_RESULT_ACCEPTED if self._set_mode(MODE_AUTO) else MAV_RESULT_FAILED
            if result != MAV_RESULT_ACCEPTED:
                self._text(link, M.MAV_SEVERITY_WARNING, "Mission start refused")
        elif cmd == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            seq = int(p[0]) if math.isfinite(p[0]) and 0 <= p[0] < 65536 else -1
            if seq >= 0 and self.mission.set_current_allowed(seq) and v.set_current(max(1, seq)):
                result = MAV_RESULT_ACCEPTED
                link.send(self._mission_current_msg(seq))
            else:
                result = MAV_RESULT_FAILED
                self._text(link, M.MAV_SEVERITY_WARNING, f"Cannot set mission current to {p[0]:g}")
        elif cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(link, p)
        elif cmd == M.MAV_CMD_REQUEST_MESSAGE:
            # ArduPlane: accepted for anything it can send, even when it has nothing to send now
            mid = int(p[0]) if math.isfinite(p[0]) and 0 <= p[0] < 2**24 else -1
            known = mid in STREAMABLE or mid in ACCEPTED_NOT_SENT
            msg = self._build(mid) if mid in STREAMABLE else None
            self._ack(link, cmd, MAV_RESULT_ACCEPTED if known else MAV_RESULT_FAILED, m)
            if msg is not None:
                link.send(msg)
            return
        elif cmd == M.MAV_CMD_DO_CHANGE_SPEED:
            result = self._change_speed(link, p)
        elif cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self._ack(link, cmd, MAV_RESULT_ACCEPTED, m)
            link.send(self._build(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
            return
        elif cmd == M.MAV_CMD_GET_HOME_POSITION:
            self._ack(link, cmd, MAV_RESULT_ACCEPTED, m)
            link.send(self._build(M.MAVLINK_MSG_ID_HOME_POSITION))
            return
        elif cmd == M.MAV_CMD_DO_REPOSITION and name == "COMMAND_INT":   # ArduPlane: COMMAND_LONG unsupported
            lat, lon = p5 / 1e7, p6 / 1e7
            change_mode = math.isfinite(p[1]) and int(p[1]) & M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
            if change_mode and int(v.mode) != MODE_GUIDED:
                self._set_mode(MODE_GUIDED)
            if (int(v.mode) == MODE_GUIDED and all(map(math.isfinite, (lat, lon, p7)))
                    and abs(lat) <= 90 and abs(lon) <= 180):
                radius = abs(p[2]) if math.isfinite(p[2]) and abs(p[2]) > 1 else None
                v.set_guided_target(lat, lon, p7, radius)
                result = MAV_RESULT_ACCEPTED
            else:
                result = MAV_RESULT_FAILED
        if result == MAV_RESULT_UNSUPPORTED and cmd not in (M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_DO_SET_MODE):
            log.debug("unsupported command %s", cmd)
        self._ack(link, cmd, result, m)

    def _change_speed(self, link: _Link, p: list[float]) -> int:
        """DO_CHANGE_SPEED as ArduPlane answers it: only in AUTO, GUIDED (and AVOID_ADSB); airspeed
        (type 0) within AIRSPEED_MIN..MAX or -2 (back to cruise); ground speed (type 1) accepted."""
        v = self.vehicle
        if int(v.mode) not in (MODE_AUTO, MODE_GUIDED, MODE_AVOID_ADSB) or not all(map(math.isfinite, p[:2])):
            return MAV_RESULT_FAILED
        nav = getattr(v, "nav", None)
        kind, speed = int(p[0]), p[1]
        if kind == 0:
            if speed == -2.0:
                if nav is not None:
                    nav.new_airspeed = None
                return MAV_RESULT_ACCEPTED
            lo = self.params.get("AIRSPEED_MIN") if "AIRSPEED_MIN" in self.params else 9.0
            hi = self.params.get("AIRSPEED_MAX") if "AIRSPEED_MAX" in self.params else 30.0
            if lo <= speed <= hi:
                if nav is not None:
                    nav.new_airspeed = float(speed)
                self._text(link, M.MAV_SEVERITY_INFO, f"Set airspeed {int(speed)} m/s")
                return MAV_RESULT_ACCEPTED
            return MAV_RESULT_FAILED
        if kind == 1:
            # ArduPlane sets its minimum ground speed; the simulator does not model that limit
            self._text(link, M.MAV_SEVERITY_INFO, f"Set groundspeed {int(speed)}")
            return MAV_RESULT_ACCEPTED
        return MAV_RESULT_FAILED

    def _set_interval(self, link: _Link, p: list[float]) -> int:
        if not all(math.isfinite(x) for x in p[:3]):
            return MAV_RESULT_DENIED
        if p[2] != 0:
            return MAV_RESULT_DENIED        # response target: only "the requester" (0) is supported
        mid, interval_us = int(p[0]), int(p[1])
        if mid in ACCEPTED_NOT_SENT:
            return MAV_RESULT_ACCEPTED
        if mid not in STREAMABLE:
            return MAV_RESULT_DENIED        # ArduPlane: DENIED for what it cannot send
        if interval_us == 0:
            interval = DEFAULT_STREAMS.get(mid, 0.0)
        elif interval_us < 0:
            interval = 0.0                  # -1 (any negative): stop sending
        else:
            interval = min(60.0, max(0.001, interval_us / 1e6))
        link.intervals[mid] = interval
        link.next_due[mid] = self.sim_time_s + (interval if interval > 0 else 0.0)
        link.next_min_due = self.sim_time_s
        return MAV_RESULT_ACCEPTED
