"""A small MAVLink vehicle for testing the link client: pymavlink over UDP loopback, in a thread.

It listens on an ephemeral port (``udpin:127.0.0.1:0``); clients connect to ``peer.connection_string``
(``udpout:127.0.0.1:PORT``). It speaks the mission protocol either as ArduPilot does (home at seq 0,
``MISSION_REQUEST``, items stored as they arrive with ArduPlane's quantisation, re-request every
``rerequest_s``, ``OPERATION_CANCELLED`` after ``upload_timeout_s``) or as PX4 does (no home,
``MISSION_REQUEST_INT``, the new mission replaces the old one only when complete). Knobs (see
:class:`PeerConfig`) make it misbehave: repeat or reorder requests, answer with an error ACK, stop
answering, fall silent altogether, drop packets, corrupt what it stores, require signing, refuse
downloads, answer late upload items with ``MISSION_ACK(ERROR)`` or send such stray ACKs mid-download.

It also answers COMMAND_LONG (arm, mode, message interval, mission start, set current),
PARAM_REQUEST_READ, and streams simple telemetry from a point-mass that flies its mission in AUTO.
The storage model here is written separately from the client's comparison on purpose.
"""

from __future__ import annotations

import math
import random
import threading
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

EARTH_R = 6378137.0


@dataclass
class PeerConfig:
    autopilot: str = "ardupilot"            # or "px4"
    system: int = 1
    component: int = 1
    request_kind: Optional[str] = None      # "MISSION_REQUEST" / "MISSION_REQUEST_INT"; default per autopilot
    repeat_requests: frozenset = frozenset()  # seqs whose request is sent twice back to back
    request_order: Optional[list] = None    # the order in which seqs are requested (non-ArduPilot test)
    error_at_count: Optional[int] = None    # MISSION_ACK code sent in reply to MISSION_COUNT
    error_at_item: Optional[tuple] = None   # (seq, MAV_MISSION_RESULT) sent when that item arrives
    stop_after_items: Optional[int] = None  # mission protocol goes quiet after storing this many items
    silent_after_items: Optional[int] = None  # everything goes quiet (lost link) after this many items
    drop: float = 0.0                       # probability of dropping each packet, both ways
    seed: int = 0
    rerequest_s: float = 1.0
    upload_timeout_s: float = 8.0
    capacity: int = 650
    not_ready_s: float = 0.0                # capacity 0 for this long after start (ArduPilot at boot)
    corrupt: Optional[tuple] = None         # (seq, field, delta): alter a stored item after upload
    answer_stray_items: bool = False        # MISSION_ACK(ERROR) for an item outside an upload (ArduPilot)
    refuse_download: Optional[int] = None   # MISSION_ACK code sent instead of MISSION_COUNT, every time
    refuse_item: Optional[tuple] = None     # (seq, code): MISSION_ACK instead of that item (None: silence)
    # "count" or a seq -> ((code, mission_type), ...): MISSION_ACKs sent once just before that download
    # answer (as a late upload item reaching the vehicle then would make), even when the protocol is quiet
    stray_acks: dict = field(default_factory=dict)
    heartbeat_s: float = 0.25
    params: dict = field(default_factory=lambda: {
        "ROLL_LIMIT_DEG": 65.0, "AIRSPEED_CRUISE": 22.0, "WP_LOITER_RAD": 80.0,
        "NAVL1_PERIOD": 15.0, "NAVL1_DAMPING": 0.75, "WP_RADIUS": 50.0})
    signing_key: Optional[bytes] = None     # require signed packets and sign outgoing ones
    arm_refuse: Optional[str] = None        # refuse to arm, with this STATUSTEXT reason
    disarm_refuse: bool = False
    ignore_commands: frozenset = frozenset()  # COMMAND_LONG ids never answered
    unsupported_commands: frozenset = frozenset()  # COMMAND_LONG ids answered UNSUPPORTED
    armed: bool = False
    mode: int = 12                          # ArduPlane LOITER (PX4: custom mode number)
    home: tuple = (-35.363262, 149.165237, 584.0)
    start: tuple = (-35.363262, 149.165237, 100.0)  # lat, lon, alt above home
    heading_deg: float = 90.0
    speed_ms: float = 22.0
    telemetry_hz: float = 10.0
    speedup: float = 1.0


class Peer(threading.Thread):
    """The vehicle. Use as a context manager; ``stats`` counts what happened."""

    def __init__(self, config: Optional[PeerConfig] = None, **overrides):
        super().__init__(name="mavlink-peer", daemon=True)
        cfg = config or PeerConfig()
        for k, v in overrides.items():
            if not hasattr(cfg, k):
                raise TypeError(f"unknown peer option {k}")
            setattr(cfg, k, v)
        self.cfg = cfg
        self.started_at = time.monotonic()
        self.ardupilot = cfg.autopilot == "ardupilot"
        self.conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=cfg.system,
                                               source_component=cfg.component)
        self.conn.mav = mav2.MAVLink(self.conn, srcSystem=cfg.system, srcComponent=cfg.component)
        self.conn.mav.robust_parsing = True
        self.conn.first_byte = False
        if cfg.signing_key is not None:
            self.conn.setup_signing(cfg.signing_key, sign_outgoing=True, allow_unsigned_callback=None,
                                    link_id=0)
        self.port = self.conn.port.getsockname()[1]
        self.rng = random.Random(cfg.seed)
        self.lock = threading.Lock()
        self.stop_event = threading.Event()
        self.stats = {"received": 0, "dropped_in": 0, "dropped_out": 0, "items_received": 0,
                      "requests_sent": 0, "bad_data": 0, "commands": [], "intervals": {},
                      "uploads_completed": 0, "param_reads": 0, "mavlink2_in": 0, "mavlink1_in": 0,
                      "stray_items": 0, "stray_acks_sent": 0}
        # mission state: list of stored items (dicts); ArduPilot keeps home separately at seq 0
        self.mission: list[dict] = []
        self.current_seq = 0
        self.receiving = False
        self.pending: list = []
        self.expected: Optional[int] = None
        self.order: list[int] = []
        self.order_i = 0
        self.upload_count = 0
        self.last_item_time = 0.0
        self.last_request_time = 0.0
        self.quiet_mission = False
        self.silent = False
        self.armed = cfg.armed
        self.mode = cfg.mode
        lat, lon, alt = cfg.start
        self.lat, self.lon, self.alt_rel = lat, lon, alt
        self.heading = cfg.heading_deg
        self.reached: list[int] = []
        self._repeated: set = set()
        self._next_hb = 0.0
        self._next_tel = 0.0
        self._last_step = time.monotonic()
        self.boot = time.monotonic()

    # ------------------------------------------------------------------ lifecycle
    @property
    def connection_string(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def __enter__(self) -> "Peer":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self) -> None:
        self.stop_event.set()
        if self.is_alive():
            self.join(timeout=3.0)
        self.conn.close()

    # ------------------------------------------------------------------ helpers
    def send(self, msg) -> None:
        if self.silent:
            return
        if self.cfg.drop and self.rng.random() < self.cfg.drop:
            self.stats["dropped_out"] += 1
            return
        if not self.conn.clients:
            return
        self.conn.mav.send(msg)

    def mission_items_for_download(self) -> list[dict]:
        """What a download returns: home + stored (ArduPilot) or stored (PX4)."""
        with self.lock:
            items = [dict(it) for it in self.mission]
        if self.ardupilot:
            hlat, hlon, halt = self.cfg.home
            home = dict(command=16, frame=0, p1=0.0, p2=0.0, p3=0.0, p4=0.0,
                        x=int(round(hlat * 1e7)), y=int(round(hlon * 1e7)), z=halt)
            return [home] + items
        return items

    def stored_mission(self) -> list[dict]:
        """The items the vehicle holds (ArduPilot: without home)."""
        with self.lock:
            return [dict(it) for it in self.mission]

    @property
    def request_kind(self) -> str:
        return self.cfg.request_kind or ("MISSION_REQUEST" if self.ardupilot else "MISSION_REQUEST_INT")

    def _for_me(self, msg) -> bool:
        ts = getattr(msg, "target_system", self.cfg.system)
        return ts in (0, self.cfg.system)

    def _ack(self, code: int, mission_type: int = 0) -> None:
        self.send(self.conn.mav.mission_ack_encode(255, 190, code, mission_type))

    def _stray_acks(self, key) -> None:
        for code, mission_type in self.cfg.stray_acks.pop(key, ()):
            self.stats["stray_acks_sent"] += 1
            self._ack(code, mission_type)

    def _text(self, text: str, severity: int = 4) -> None:
        self.send(self.conn.mav.statustext_encode(severity, text.encode()[:50]))

    # ------------------------------------------------------------------ storage model (ArduPlane)
    @staticmethod
    def _store_ardupilot(m) -> tuple[int, Optional[dict]]:
        p = [m.param1, m.param2, m.param3, m.param4]
        cmd = m.command
        if any(math.isinf(v) for v in p):
            return 6 + [math.isinf(v) for v in p].index(True), None
        for i, v in enumerate(p):
            if math.isnan(v) and not (i == 3 and cmd in (16, 17, 21, 22)):
                return 6 + i, None
        if cmd not in (16, 17, 18, 19, 20, 21, 22, 177, 178):
            return 3, None
        if m.frame not in (0, 3, 5, 6):
            return 2, None
        q = [0.0, 0.0, 0.0, 0.0]
        if cmd == 16:
            q[1] = float(min(255, max(0, int(p[1]))))
            q[2] = float(min(255, max(0, int(p[2]))))
        elif cmd == 17:
            q[2] = math.copysign(float(int(abs(p[2]))), p[2])
        elif cmd == 18:
            q[0] = float(min(255, max(0, int(p[0]))))
            r = abs(p[2])
            r = float(int(r)) if r <= 255 else float(min(255, int(r / 10)) * 10)
            q[2] = -r if p[2] < 0 else r
            q[3] = 1.0 if p[3] > 0 else 0.0
        elif cmd == 19:
            q[0] = float(int(max(p[0], 0)))
            q[2] = -1.0 if p[2] < 0 else 1.0
            q[3] = 1.0 if p[3] > 0 else 0.0
        elif cmd == 21:
            q[0] = float(int(max(p[0], 0)))
            q[3] = -1.0 if p[3] < 0 else 1.0
        elif cmd == 22:
            q[0] = float(int(max(p[0], 0)))
        elif cmd == 177:
            q[0], q[1] = float(int(p[0])), float(int(p[1]))
        elif cmd == 178:
            q[0], q[1], q[2] = float(int(p[0])), p[1], float(int(p[2]))
        loc = cmd in (16, 17, 18, 19, 21, 22)
        frame = {5: 0, 6: 3}.get(m.frame, m.frame) if loc else 0
        return 0, dict(command=cmd, frame=frame, p1=q[0], p2=q[1], p3=q[2], p4=q[3],
                       x=m.x if loc else 0, y=m.y if loc else 0,
                       z=(int(m.z * 100) / 100.0) if loc else 0.0)

    # ------------------------------------------------------------------ storage model (PX4)
    # PX4's mission manager (src/modules/mavlink/mavlink_mission.cpp, read to learn the behaviour)
    # turns an item with a position into named fields and back: only some params survive, flags
    # become 0/1, yaw goes through radians wrapped to [0, 2 pi). Items in MAV_FRAME_MISSION keep
    # all seven numbers. Downloads (MISSION_ITEM_INT) report the INT frames 5/6.
    _PX4_POSITIONAL = {   # command -> what each of param1..4 becomes: keep, flag, yaw or 0
        16: ("keep", "keep", 0, "yaw"), 17: (0, 0, "keep", "yaw"), 19: ("keep", "flag", "keep", "flag"),
        21: (0, "keep", 0, "yaw"), 22: (0, 0, 0, "yaw"), 31: ("flag", "keep", 0, "flag"),
        84: (0, 0, 0, "yaw"), 85: (0, 0, 0, "yaw")}
    _PX4_MISSION_FRAME = frozenset({177, 178, 179, 189, 20, 93, 112, 114, 206, 214, 2000, 2001, 2500, 2501, 3000})

    @staticmethod
    def _px4_yaw(deg: float) -> float:
        if not math.isfinite(deg):
            return deg
        rad = math.radians(float(np.float32(deg))) % (2.0 * math.pi)
        return float(np.float32(math.degrees(float(np.float32(rad)))))

    @classmethod
    def _store_px4(cls, m) -> tuple[int, Optional[dict]]:
        p = [m.param1, m.param2, m.param3, m.param4]
        if m.frame in (0, 3, 5, 6):
            rule = cls._PX4_POSITIONAL.get(m.command)
            if rule is None:
                return 3, None                      # e.g. NAV_LOITER_TURNS: UNSUPPORTED
            q = []
            for v, r in zip(p, rule):
                if r == "keep":
                    q.append(float(np.float32(v)))
                elif r == "flag":
                    q.append(1.0 if v > 0 else 0.0)
                elif r == "yaw":
                    q.append(cls._px4_yaw(v))
                else:
                    q.append(0.0)
            frame = 6 if m.frame in (3, 6) else 5
            return 0, dict(command=m.command, frame=frame, p1=q[0], p2=q[1], p3=q[2], p4=q[3],
                           x=m.x, y=m.y, z=float(np.float32(m.z)))
        if m.frame == 2:
            if m.command not in cls._PX4_MISSION_FRAME:
                return 3, None
            if m.command == 177:                    # jump target and repeat count are integers
                p = [float(int(p[0])), float(int(p[1])), p[2], p[3]]
            return 0, dict(command=m.command, frame=2, p1=p[0], p2=p[1], p3=p[2], p4=p[3], x=m.x, y=m.y, z=m.z)
        return 2, None                              # UNSUPPORTED_FRAME

    # ------------------------------------------------------------------ mission protocol
    def _request(self, seq: int) -> None:
        kind = self.request_kind
        if kind == "MISSION_REQUEST":
            msg = self.conn.mav.mission_request_encode(255, 190, seq, 0)
        else:
            msg = self.conn.mav.mission_request_int_encode(255, 190, seq, 0)
        self.send(msg)
        self.stats["requests_sent"] += 1
        self.last_request_time = time.monotonic()
        if seq in self.cfg.repeat_requests and seq not in self._repeated:
            self._repeated.add(seq)
            self.send(msg)
            self.stats["requests_sent"] += 1

    def _on_count(self, m) -> None:
        if self.quiet_mission:
            return
        cfg = self.cfg
        if cfg.error_at_count is not None:
            self._ack(cfg.error_at_count)
            return
        n = int(m.count)
        real = n - 1 if self.ardupilot else n
        capacity = 0 if time.monotonic() - self.started_at < cfg.not_ready_s else cfg.capacity
        if real > capacity:
            self._text(f"Only {capacity} items are supported")
            self._ack(4)
            return
        self._repeated = set()
        self.upload_count = n
        if self.ardupilot:
            with self.lock:
                del self.mission[max(n - 1, 0):]  # truncation happens at once (not atomic)
        self.pending = [None] * n
        if n == 0:
            with self.lock:
                self.mission = []
            self._ack(0)
            return
        self.order = list(cfg.request_order) if cfg.request_order else list(range(n))
        self.order_i = 0
        self.receiving = True
        self.last_item_time = time.monotonic()
        self._request(self.order[0])

    def _on_item(self, m) -> None:
        if self.quiet_mission:
            return
        if not self.receiving:
            self.stats["stray_items"] += 1
            if self.cfg.answer_stray_items:
                self._ack(1)  # ERROR: ArduPilot's answer to an item when no upload is in progress
            return
        cfg = self.cfg
        expected = self.order[self.order_i]
        if m.seq != expected:
            self._ack(13)  # INVALID_SEQUENCE; the upload continues (ArduPilot)
            return
        if m.get_type() != "MISSION_ITEM_INT":
            self._text("got MISSION_ITEM; use MISSION_ITEM_INT")
        self.stats["items_received"] += 1
        self.last_item_time = time.monotonic()
        if cfg.error_at_item is not None and cfg.error_at_item[0] == m.seq:
            self.receiving = False
            self._ack(cfg.error_at_item[1])
            return
        if self.ardupilot:
            if m.seq == 0:
                code, stored = 0, None  # home: accepted, not stored
            else:
                code, stored = self._store_ardupilot(m)
            if code:
                self.receiving = False
                self._ack(code)
                return
            if stored is not None:
                with self.lock:
                    idx = m.seq - 1
                    if idx < len(self.mission):
                        self.mission[idx] = stored
                    else:
                        self.mission.append(stored)
        else:
            code, stored = self._store_px4(m)
            if code:
                self.receiving = False
                self._ack(code)
                return
            self.pending[m.seq] = stored
        self.order_i += 1
        if cfg.silent_after_items is not None and self.stats["items_received"] >= cfg.silent_after_items:
            self.silent = True
            return
        if cfg.stop_after_items is not None and self.stats["items_received"] >= cfg.stop_after_items:
            self.quiet_mission = True
            return
        if self.order_i >= len(self.order):
            self.receiving = False
            if not self.ardupilot:
                with self.lock:
                    self.mission = list(self.pending)
            self._apply_corruption()
            self.stats["uploads_completed"] += 1
            self.current_seq = 1 if self.ardupilot else 0
            self._ack(0)
            return
        self._request(self.order[self.order_i])

    def _apply_corruption(self) -> None:
        if self.cfg.corrupt is None:
            return
        seq, fld, delta = self.cfg.corrupt
        idx = seq - 1 if self.ardupilot else seq
        with self.lock:
            if 0 <= idx < len(self.mission):
                self.mission[idx][fld] = self.mission[idx][fld] + delta

    def _on_request_list(self, m) -> None:
        self._stray_acks("count")
        if self.quiet_mission:
            return
        if self.receiving:
            self._ack(14)
            return
        if self.cfg.refuse_download is not None:
            self._ack(self.cfg.refuse_download)
            return
        self.send(self.conn.mav.mission_count_encode(255, 190, len(self.mission_items_for_download()), 0))

    def _on_request_int(self, m) -> None:
        if self.quiet_mission:
            return
        if self.receiving:
            self._ack(14)
            return
        items = self.mission_items_for_download()
        if m.seq >= len(items):
            self._ack(13)
            return
        self._stray_acks(m.seq)
        if self.cfg.refuse_item is not None and self.cfg.refuse_item[0] == m.seq:
            if self.cfg.refuse_item[1] is not None:
                self._ack(self.cfg.refuse_item[1])
            return
        it = items[m.seq]
        self.send(self.conn.mav.mission_item_int_encode(
            255, 190, m.seq, it["frame"], it["command"], 1 if m.seq == self.current_seq else 0, 1,
            it["p1"], it["p2"], it["p3"], it["p4"], it["x"], it["y"], it["z"], 0))

    def _on_clear(self, m) -> None:
        if self.quiet_mission:
            return
        with self.lock:
            self.mission = []
        self._ack(0)

    # ------------------------------------------------------------------ commands
    def _cmd_ack(self, command: int, result: int) -> None:
        self.send(self.conn.mav.command_ack_encode(command, result, 0, 0, 255, 190))

    def _on_command(self, m) -> None:
        cmd = int(m.command)
        self.stats["commands"].append((cmd, m.param1, m.param2, m.param3))
        if cmd in self.cfg.ignore_commands:
            return
        if cmd in self.cfg.unsupported_commands:
            self._cmd_ack(cmd, 3)
            return
        if cmd == 400:
            if m.param1 == 1:
                if self.cfg.arm_refuse:
                    self._text(self.cfg.arm_refuse, 2)
                    self._cmd_ack(cmd, 4)
                    return
                self.armed = True
            else:
                if self.cfg.disarm_refuse and self.armed:
                    self._text("Disarm refused: flying", 2)
                    self._cmd_ack(cmd, 1)
                    return
                self.armed = False
            self._cmd_ack(cmd, 0)
        elif cmd == 176:
            if self.ardupilot:
                mode = int(m.param2)
                if mode not in (0, 1, 2, 5, 6, 7, 10, 11, 12, 13, 15):
                    self._cmd_ack(cmd, 2)
                    return
            else:
                mode = (int(m.param2) << 16) | (int(m.param3) << 24)
            self.mode = mode
            self._cmd_ack(cmd, 0)
            self._heartbeat()
        elif cmd == 511:
            if m.param3 != 0:
                self._cmd_ack(cmd, 2)
                return
            self.stats["intervals"][int(m.param1)] = m.param2
            self._cmd_ack(cmd, 0)
        elif cmd == 300:
            if not self.mission:
                self._cmd_ack(cmd, 4)
                return
            self.mode = 10 if self.ardupilot else (4 << 16) | (4 << 24)
            self._cmd_ack(cmd, 0)
        elif cmd == 224:
            self._set_current(int(m.param1), cmd)
        else:
            self._cmd_ack(cmd, 3)

    def _set_current(self, seq: int, cmd: Optional[int]) -> None:
        n = len(self.mission_items_for_download())
        if not (0 <= seq < n):
            if cmd is not None:
                self._cmd_ack(cmd, 2)
            self._text(f"set current {seq} refused")
            return
        self.current_seq = seq
        if cmd is not None:
            self._cmd_ack(cmd, 0)
        self.send(self.conn.mav.mission_current_encode(seq, n, 0, 0))

    def _on_param_read(self, m) -> None:
        self.stats["param_reads"] += 1
        name = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
        name = name.rstrip("\x00")
        params = self.cfg.params
        if name not in params:
            return
        idx = sorted(params).index(name)
        self.send(self.conn.mav.param_value_encode(name.encode(), float(params[name]), 9, len(params), idx))

    # ------------------------------------------------------------------ flight (point mass)
    def _nav_target(self) -> Optional[dict]:
        items = self.mission_items_for_download()
        if not (0 <= self.current_seq < len(items)):
            return None
        return items[self.current_seq]

    def _step(self, dt: float) -> None:
        v = self.cfg.speed_ms
        auto = (self.mode == 10) if self.ardupilot else (self.mode == ((4 << 16) | (4 << 24)))
        target = self._nav_target() if auto else None
        if target is not None and target["command"] in (16, 17, 18, 19):
            tlat, tlon = target["x"] / 1e7, target["y"] / 1e7
            dn = (tlat - self.lat) * math.pi / 180 * EARTH_R
            de = (tlon - self.lon) * math.pi / 180 * EARTH_R * math.cos(math.radians(self.lat))
            dist = math.hypot(dn, de)
            radius = abs(target["p3"]) if target["command"] != 16 else 0.0
            if target["command"] == 16 or dist > radius + v * dt * 2 + 1.0:
                if target["command"] == 16 and dist < max(v * dt * 1.5, 5.0):
                    self.reached.append(self.current_seq)
                    self.send(self.conn.mav.mission_item_reached_encode(self.current_seq))
                    self.current_seq += 1
                    n = len(self.mission_items_for_download())
                    self.send(self.conn.mav.mission_current_encode(min(self.current_seq, n - 1), n, 0, 0))
                self.heading = math.degrees(math.atan2(de, dn)) % 360.0
            else:
                # on the circle: fly tangent (clockwise if p3 >= 0)
                bearing_from_c = math.degrees(math.atan2(-de, -dn))
                cw = target["p3"] >= 0
                self.heading = (bearing_from_c + (90.0 if cw else -90.0)) % 360.0
                # keep on the circle
                ang = math.radians(bearing_from_c) + (v * dt / max(radius, 1.0)) * (1 if cw else -1)
                n_off, e_off = radius * math.cos(ang), radius * math.sin(ang)
                self.lat = tlat + math.degrees(n_off / EARTH_R)
                self.lon = tlon + math.degrees(e_off / (EARTH_R * math.cos(math.radians(tlat))))
                return
        h = math.radians(self.heading)
        self.lat += math.degrees(v * dt * math.cos(h) / EARTH_R)
        self.lon += math.degrees(v * dt * math.sin(h) / (EARTH_R * math.cos(math.radians(self.lat))))

    def _heartbeat(self) -> None:
        if self.ardupilot:
            hb = self.conn.mav.heartbeat_encode(1, 3, 1 | (128 if self.armed else 0), self.mode, 4, 3)
        else:
            hb = self.conn.mav.heartbeat_encode(1, 12, 1 | (128 if self.armed else 0), self.mode, 4, 3)
        self.send(hb)

    def _telemetry(self) -> None:
        h = math.radians(self.heading)
        v = self.cfg.speed_ms
        t_ms = int((time.monotonic() - self.boot) * 1000 * self.cfg.speedup)
        self.send(self.conn.mav.global_position_int_encode(
            t_ms, int(self.lat * 1e7), int(self.lon * 1e7), int((self.alt_rel + self.cfg.home[2]) * 1000),
            int(self.alt_rel * 1000), int(v * math.cos(h) * 100), int(v * math.sin(h) * 100), 0,
            int(self.heading * 100) % 36000))
        self.send(self.conn.mav.vfr_hud_encode(v, v, int(self.heading) % 360, 50,
                                               self.alt_rel + self.cfg.home[2], 0.0))
        n = len(self.mission_items_for_download())
        self.send(self.conn.mav.mission_current_encode(self.current_seq, n, 0, 0))

    # ------------------------------------------------------------------ main loop
    def run(self) -> None:
        cfg = self.cfg
        handlers = {
            "MISSION_COUNT": self._on_count, "MISSION_ITEM_INT": self._on_item, "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list, "MISSION_REQUEST_INT": self._on_request_int,
            "MISSION_REQUEST": self._on_request_int, "MISSION_CLEAR_ALL": self._on_clear,
            "COMMAND_LONG": self._on_command, "PARAM_REQUEST_READ": self._on_param_read,
            "MISSION_SET_CURRENT": lambda m: self._set_current(int(m.seq), None),
        }
        while not self.stop_event.is_set():
            now = time.monotonic()
            if now >= self._next_hb:
                self._next_hb = now + cfg.heartbeat_s
                self._heartbeat()
            if cfg.telemetry_hz > 0 and now >= self._next_tel:
                self._next_tel = now + 1.0 / cfg.telemetry_hz
                self._telemetry()
            dt = (now - self._last_step) * cfg.speedup
            self._last_step = now
            self._step(dt)
            if self.receiving and not self.quiet_mission and not self.silent:
                if now - self.last_item_time > cfg.upload_timeout_s:
                    self.receiving = False
                    self._ack(15)
                elif now - self.last_request_time > cfg.rerequest_s:
                    self._request(self.order[self.order_i])
            try:
                self.conn.select(0.01)
                while True:
                    m = self.conn.recv_msg()
                    if m is None:
                        break
                    if m.get_type() == "BAD_DATA":
                        self.stats["bad_data"] += 1
                        continue
                    self.stats["received"] += 1
                    self.stats["mavlink2_in" if bytes(m.get_msgbuf())[0] == 0xFD else "mavlink1_in"] += 1
                    if self.silent:
                        continue
                    if cfg.drop and self.rng.random() < cfg.drop:
                        self.stats["dropped_in"] += 1
                        continue
                    if not self._for_me(m):
                        continue
                    h = handlers.get(m.get_type())
                    if h is not None:
                        h(m)
            except OSError:
                if self.stop_event.is_set():
                    return
