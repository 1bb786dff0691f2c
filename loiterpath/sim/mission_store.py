"""ArduPlane-like mission storage and the MAVLink mission protocol state machine (no sockets).

The rules follow what ArduPilot's source does (libraries/GCS_MAVLink/MissionItemProtocol*.cpp and
libraries/AP_Mission/AP_Mission.cpp, read to learn the behaviour; nothing is copied):

* Seq 0 is home. Reading item 0 always returns the vehicle's home (``NAV_WAYPOINT``, frame 0,
  altitude AMSL) even when the mission is empty; an uploaded item 0 is checked like any other item,
  then accepted and not kept.
* Upload: ``MISSION_COUNT`` truncates the stored mission at once (upload is not atomic), the vehicle
  asks for each item with the old ``MISSION_REQUEST``, re-asks every ~1 s (sim time) and cancels with
  ``MISSION_ACK(OPERATION_CANCELLED)`` after ~8 s without an item. An item with the wrong seq is
  answered ``INVALID_SEQUENCE`` and the upload goes on; an item that fails conversion ends the upload
  with that result and leaves the old tail and the new head mixed. Only the system/component that
  started an upload may feed or restart it; others get ``DENIED``; downloads are ``DENIED`` while
  uploading.
* Conversion (``mavlink_int_to_mission_cmd``): NaN only in param4 of ``NAV_WAYPOINT``, ``NAV_LAND``,
  ``NAV_TAKEOFF`` (any NaN elsewhere, any infinity anywhere -> ``INVALID_PARAMn``); command 0 ->
  ``INVALID``; unknown command -> ``UNSUPPORTED``; latitude/longitude out of range ->
  ``INVALID_PARAM5_X``/``INVALID_PARAM6_Y``; NaN or ``|alt| >= 83000`` m -> ``INVALID_PARAM7``;
  frames 0/2/5 absolute, 3/6 above home, 10/11 above terrain, else ``UNSUPPORTED_FRAME``.
* Storage quantisation (what a download shows): see :func:`quantise`.
* Downloads report frames 0 (absolute), 3 (above home) and 10 (above terrain).

Time is passed in by the caller (simulated seconds) so timeouts scale with the simulator's speedup.
Every output is an :class:`Outgoing` addressed to the link token the caller gave with the input.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

from ..mission.items import (  # noqa: F401  (the MAV_MISSION_* results are also used as this module's names)
    MAV_CMD_CONDITION_DELAY,
    MAV_CMD_CONDITION_DISTANCE,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_DO_JUMP,
    MAV_CMD_DO_LAND_START,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LOITER_TO_ALT,
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RALLY_POINT,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_MISSION_ACCEPTED,
    MAV_MISSION_DENIED,
    MAV_MISSION_ERROR,
    MAV_MISSION_INVALID,
    MAV_MISSION_INVALID_PARAM1,
    MAV_MISSION_INVALID_PARAM5_X,
    MAV_MISSION_INVALID_PARAM6_Y,
    MAV_MISSION_INVALID_PARAM7,
    MAV_MISSION_INVALID_SEQUENCE,
    MAV_MISSION_NO_SPACE,
    MAV_MISSION_OPERATION_CANCELLED,
    MAV_MISSION_TYPE_FENCE,
    MAV_MISSION_TYPE_MISSION,
    MAV_MISSION_TYPE_RALLY,
    MAV_MISSION_UNSUPPORTED,
    MAV_MISSION_UNSUPPORTED_FRAME,
    MAV_SEVERITY_INFO,
    MAV_SEVERITY_WARNING,
    MissionItem,
)
from ..mission.quantize import ardupilot_loiter_radius, float32

log = logging.getLogger(__name__)

FENCE_COMMANDS = frozenset({5000, 5001, 5002, 5003, 5004})

#: Commands stored with a location (frame, lat, lon, alt are checked and kept).
LOCATION_COMMANDS = frozenset({
    MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_LOITER_TO_ALT, MAV_CMD_DO_LAND_START,
})
#: Commands this simulator stores; anything else is answered ``UNSUPPORTED``.
SUPPORTED_COMMANDS = LOCATION_COMMANDS | {
    MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_CONDITION_DELAY, MAV_CMD_CONDITION_DISTANCE,
    MAV_CMD_DO_JUMP, MAV_CMD_DO_CHANGE_SPEED,
}
#: Commands whose param4 may be NaN (every other NaN is refused).
NAN_PARAM4_COMMANDS = frozenset({MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF})

LOCATION_ALT_MAX_M = 83000.0
UPLOAD_TIMEOUT_S = 8.0
REREQUEST_S = 1.0
DEFAULT_CAPACITY = 650        # SITL's mission storage holds about this many items
FENCE_CAPACITY = 84
RALLY_CAPACITY = 10

# frames
_ABSOLUTE_FRAMES = frozenset({0, 2, 5})
_RELATIVE_FRAMES = frozenset({3, 6})
_TERRAIN_FRAMES = frozenset({10, 11})


@dataclass(frozen=True)
class WireItem:
    """A mission item as it travels: MISSION_ITEM_INT fields (``x``/``y`` int degE7, ``z`` metres)."""

    seq: int
    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    current: int = 0
    autocontinue: int = 1
    mission_type: int = MAV_MISSION_TYPE_MISSION

    def to_mission_item(self) -> MissionItem:
        """The item in the project's type (lat/lon degrees)."""
        return MissionItem(command=self.command, frame=self.frame, param1=self.param1, param2=self.param2,
                           param3=self.param3, param4=self.param4, lat_deg=self.x / 1e7, lon_deg=self.y / 1e7,
                           alt_m=self.z, autocontinue=bool(self.autocontinue), current=bool(self.current))


@dataclass(frozen=True)
class Outgoing:
    """A message to send: ``link`` is the caller's token, ``name`` the MAVLink message name."""

    link: Any
    name: str
    fields: dict = field(default_factory=dict)


def _u(value: float, hi: int) -> int:
    """Float -> unsigned integer as the autopilot stores it: truncated, clamped to 0..hi."""
    if not math.isfinite(value) or value <= 0:
        return 0
    return min(hi, int(value))


def check_params(command: int, params: Sequence[float]) -> int:
    """ArduPilot's NaN/infinity rule: the ``MAV_MISSION_RESULT`` for params 1-4 (0 if fine)."""
    for i, p in enumerate(params):
        if math.isinf(p):
            return MAV_MISSION_INVALID_PARAM1 + i
        if math.isnan(p) and not (i == 3 and command in NAN_PARAM4_COMMANDS):
            return MAV_MISSION_INVALID_PARAM1 + i
    return MAV_MISSION_ACCEPTED


def quantise(command: int, p1: float, p2: float, p3: float, p4: float) -> tuple[float, float, float, float]:
    """Params 1-4 as ArduPlane stores them and a download returns them.

    * ``NAV_WAYPOINT``: param1 not stored (0); param2 acceptance radius and param3 pass-by distance
      whole metres 0..255; param4 not stored.
    * ``NAV_LOITER_UNLIM``: |param3| whole metres up to 65535, sign = direction (negative = CCW).
    * ``NAV_LOITER_TURNS``: turns truncated to a whole number, at most 255; a fraction 0 < turns < 1 is
      kept in 1/256 steps (ArduPilot master since 2024); |radius| whole metres up to 255 m, above that
      rounded down to 10 m steps up to 2550 m; sign = direction; param4 > 0 -> 1 (exit on the tangent)
      else 0; param2 not stored.
    * ``NAV_LOITER_TIME``: param1 whole seconds up to 65535; the radius is NOT stored: param3 comes back
      as -1 (CCW) or +1 (CW) and the vehicle flies WP_LOITER_RAD; param4 -> 0/1.
    * ``NAV_LAND``: param1 whole metres; param4 comes back as -1 if it was negative else +1.
    * ``NAV_TAKEOFF``: param1 (minimum pitch) whole degrees; the rest 0.
    * ``NAV_LOITER_TO_ALT``: |param2| whole metres with its sign; param4 -> 0/1.
    """
    if command == MAV_CMD_NAV_WAYPOINT:
        return (0.0, float(_u(p2, 255)), float(_u(p3, 255)), 0.0)
    if command == MAV_CMD_NAV_LOITER_UNLIM:
        r = float(_u(abs(p3), 65535))
        return (0.0, 0.0, -r if p3 < 0 else r, 0.0)
    if command == MAV_CMD_NAV_LOITER_TURNS:
        if 0.0 < p1 < 1.0:
            turns = _u(p1 * 256.0, 255) / 256.0
        else:
            turns = float(_u(p1, 255))
        a = abs(p3)
        radius = ardupilot_loiter_radius(a) if math.isfinite(a) else 0.0
        return (turns, 0.0, -radius if p3 < 0 else radius, 1.0 if p4 > 0 else 0.0)
    if command == MAV_CMD_NAV_LOITER_TIME:
        return (float(_u(p1, 65535)), 0.0, -1.0 if p3 < 0 else 1.0, 1.0 if p4 > 0 else 0.0)
    if command == MAV_CMD_NAV_LAND:
        return (float(_u(p1, 65535)), 0.0, 0.0, -1.0 if (not math.isnan(p4) and p4 < 0) else 1.0)
    if command == MAV_CMD_NAV_TAKEOFF:
        return (float(_u(p1, 65535)), 0.0, 0.0, 0.0)
    if command == MAV_CMD_NAV_LOITER_TO_ALT:
        r = float(_u(abs(p2), 65535))
        return (0.0, -r if p2 < 0 else r, 0.0, 1.0 if p4 > 0 else 0.0)
    if command == MAV_CMD_DO_JUMP:
        return (float(_u(p1, 65535)), float(max(-32768, min(32767, int(p2)))), 0.0, 0.0)
    if command == MAV_CMD_DO_CHANGE_SPEED:
        return (float(_u(p1, 255)), float(p2), float(max(-128, min(127, int(p3)))), 0.0)
    if command in (MAV_CMD_CONDITION_DELAY, MAV_CMD_CONDITION_DISTANCE):
        return (float(p1), 0.0, 0.0, 0.0)
    return (0.0, 0.0, 0.0, 0.0)


def convert_item(item: WireItem) -> tuple[int, Optional[WireItem]]:
    """Check and store one uploaded mission item the way ArduPlane does.

    Returns ``(MAV_MISSION_RESULT, stored)``; ``stored`` is the item as a download will return it
    (frame 0/3/10, quantised params, altitude truncated to whole centimetres) or None when refused.
    """
    params = (item.param1, item.param2, item.param3, item.param4)
    res = check_params(item.command, params)
    if res != MAV_MISSION_ACCEPTED:
        return res, None
    if item.command == 0:
        return MAV_MISSION_INVALID, None
    if item.command not in SUPPORTED_COMMANDS:
        return MAV_MISSION_UNSUPPORTED, None
    q = quantise(item.command, *params)
    if item.command in LOCATION_COMMANDS:
        if abs(item.x) > 900_000_000:
            return MAV_MISSION_INVALID_PARAM5_X, None
        if abs(item.y) > 1_800_000_000:
            return MAV_MISSION_INVALID_PARAM6_Y, None
        if math.isnan(item.z) or abs(item.z) >= LOCATION_ALT_MAX_M:
            return MAV_MISSION_INVALID_PARAM7, None
        if item.frame in _ABSOLUTE_FRAMES:
            frame = 0
        elif item.frame in _RELATIVE_FRAMES:
            frame = 3
        elif item.frame in _TERRAIN_FRAMES:
            frame = 10
        else:
            return MAV_MISSION_UNSUPPORTED_FRAME, None
        alt_cm = int(item.z * 100.0)          # stored as whole centimetres (truncated)
        return MAV_MISSION_ACCEPTED, WireItem(seq=item.seq, frame=frame, command=item.command,
                                              param1=q[0], param2=q[1], param3=q[2], param4=q[3],
                                              x=int(item.x), y=int(item.y), z=alt_cm / 100.0)
    return MAV_MISSION_ACCEPTED, WireItem(seq=item.seq, frame=0, command=item.command,
                                          param1=q[0], param2=q[1], param3=q[2], param4=q[3])


@dataclass
class _Upload:
    link: Any
    sysid: int
    compid: int
    request_i: int
    request_last: int
    last_receive_s: float
    last_request_s: float
    staged: list = field(default_factory=list)   # atomic (fence) uploads only
    float_warning_sent: bool = False


class _Store:
    """One item list (mission, fence or rally) plus its upload session."""

    def __init__(self, mission_type: int, capacity: int, *, has_home: bool, atomic: bool):
        self.mission_type = mission_type
        self.capacity = capacity
        self.has_home = has_home
        self.atomic = atomic
        self.items: list[WireItem] = []   # mission: index 0 is a home slot (never read back)
        self.upload: Optional[_Upload] = None


class MissionStore:
    """ArduPlane-like mission, fence and rally storage with the MAVLink mission protocol.

    ``home()`` returns the vehicle's home ``(lat_deg, lon_deg, alt_amsl_m)``; ``mission_running()``
    says whether the mission is executing (AUTO mode), when ArduPilot refuses ``MISSION_CLEAR_ALL``;
    ``current_seq()`` gives the active item (download marks it ``current``). Feed received messages
    to :meth:`handle` and call :meth:`update` regularly with the simulated time; both return the
    messages to send. :attr:`version` grows whenever the stored mission changes.
    """

    def __init__(self, home: Callable[[], tuple[float, float, float]], *, capacity: int = DEFAULT_CAPACITY,
                 mission_running: Callable[[], bool] = lambda: False,
                 current_seq: Callable[[], int] = lambda: 0,
                 fence_capacity: int = FENCE_CAPACITY, rally_capacity: int = RALLY_CAPACITY):
        if capacity < 1:
            raise ValueError("capacity must be at least 1 (the home slot)")
        self._home = home
        self._mission_running = mission_running
        self._current_seq = current_seq
        self._stores = {
            MAV_MISSION_TYPE_MISSION: _Store(MAV_MISSION_TYPE_MISSION, capacity, has_home=True, atomic=False),
            MAV_MISSION_TYPE_FENCE: _Store(MAV_MISSION_TYPE_FENCE, fence_capacity, has_home=False, atomic=True),
            MAV_MISSION_TYPE_RALLY: _Store(MAV_MISSION_TYPE_RALLY, rally_capacity, has_home=False, atomic=False),
        }
        m = self._stores[MAV_MISSION_TYPE_MISSION]
        m.items = [self._home_item()]      # a booted vehicle with home set: count 1
        self.version = 0

    # ----------------------------------------------------------------- queries
    @property
    def capacity(self) -> int:
        return self._stores[MAV_MISSION_TYPE_MISSION].capacity

    def count(self, mission_type: int = MAV_MISSION_TYPE_MISSION) -> int:
        """Number of stored items, home included for the mission (what MISSION_COUNT reports)."""
        return len(self._stores[mission_type].items)

    def receiving(self, mission_type: int = MAV_MISSION_TYPE_MISSION) -> bool:
        return self._stores[mission_type].upload is not None

    def _home_item(self) -> WireItem:
        lat, lon, alt = self._home()
        return WireItem(seq=0, frame=0, command=MAV_CMD_NAV_WAYPOINT, x=int(round(lat * 1e7)),
                        y=int(round(lon * 1e7)), z=float(alt))

    def wire_item(self, seq: int, mission_type: int = MAV_MISSION_TYPE_MISSION) -> Optional[WireItem]:
        """The item a download returns for ``seq`` (home for 0), or None if there is none."""
        st = self._stores[mission_type]
        if st.has_home and seq == 0:
            it = self._home_item()
        elif 0 <= seq < len(st.items):
            it = st.items[seq]
        else:
            return None
        cur = 1 if (st.has_home and seq >= 1 and seq == self._current_seq()) else 0
        return WireItem(seq=seq, frame=it.frame, command=it.command, param1=it.param1, param2=it.param2,
                        param3=it.param3, param4=it.param4, x=it.x, y=it.y, z=it.z, current=cur,
                        autocontinue=1, mission_type=mission_type)

    def items(self) -> list[MissionItem]:
        """The stored mission as the vehicle flies it: [0] = home (frame 0, AMSL), then the items."""
        n = max(1, self.count())
        return [self.wire_item(i).to_mission_item() for i in range(n)]  # type: ignore[union-attr]

    def set_current_allowed(self, seq: int) -> bool:
        """ArduPilot's ``set_current_cmd`` precondition: seq within the mission and a mission exists."""
        n = self.count()
        return 0 <= seq < n and n > 1

    # ---------------------------------------------------------------- protocol
    def _ack(self, link: Any, sysid: int, compid: int, result: int, mission_type: int) -> Outgoing:
        return Outgoing(link, "MISSION_ACK", {"target_system": sysid, "target_component": compid,
                                              "type": result, "mission_type": mission_type})

    def _text(self, link: Any, severity: int, text: str) -> Outgoing:
        return Outgoing(link, "STATUSTEXT", {"severity": severity, "text": text})

    def _request(self, st: _Store) -> Outgoing:
        up = st.upload
        assert up is not None
        return Outgoing(up.link, "MISSION_REQUEST", {"target_system": up.sysid, "target_component": up.compid,
                                                     "seq": up.request_i, "mission_type": st.mission_type})

    def handle(self, link: Any, name: str, msg: Any, sysid: int, compid: int, now_s: float) -> list[Outgoing]:
        """Process one received mission-protocol message; returns what to send.

        ``name`` is the MAVLink message name, ``msg`` an object with its fields as attributes
        (a pymavlink message does), ``sysid``/``compid`` the sender's, ``now_s`` simulated seconds.
        Messages that are not part of the mission protocol return ``[]``.
        """
        mtype = int(getattr(msg, "mission_type", 0) or 0)
        out: list[Outgoing] = []
        if name in ("MISSION_COUNT", "MISSION_REQUEST_LIST", "MISSION_REQUEST", "MISSION_REQUEST_INT",
                    "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL", "MISSION_WRITE_PARTIAL_LIST"):
            st = self._stores.get(mtype)
            if st is None:
                if name in ("MISSION_ITEM", "MISSION_ITEM_INT") and int(getattr(msg, "current", 0)) in (2, 3):
                    return out     # guided requests are the server's business
                return [self._ack(link, sysid, compid, MAV_MISSION_UNSUPPORTED, mtype)]
        else:
            return out
        if name == "MISSION_COUNT":
            out += self._on_count(st, link, int(msg.count), sysid, compid, now_s)
        elif name == "MISSION_REQUEST_LIST":
            if st.upload is not None:
                out.append(self._ack(link, sysid, compid, MAV_MISSION_DENIED, mtype))
            else:
                out.append(Outgoing(link, "MISSION_COUNT", {"target_system": sysid, "target_component": compid,
                                                            "count": len(st.items), "mission_type": mtype}))
        elif name in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
            out += self._on_request(st, link, int(msg.seq), sysid, compid, as_int=(name == "MISSION_REQUEST_INT"))
        elif name in ("MISSION_ITEM", "MISSION_ITEM_INT"):
            out += self._on_item(st, link, name, msg, sysid, compid, now_s)
        elif name == "MISSION_CLEAR_ALL":
            ok = st.upload is None and not (st.has_home and self._mission_running())
            if ok:
                st.items = []            # ArduPilot: count 0 afterwards; item 0 still reads as home
                if st.has_home:
                    self.version += 1
            out.append(self._ack(link, sysid, compid, MAV_MISSION_ACCEPTED if ok else MAV_MISSION_ERROR, mtype))
        elif name == "MISSION_WRITE_PARTIAL_LIST":
            out += self._on_partial(st, link, msg, sysid, compid, now_s)
        return out

    def _on_count(self, st: _Store, link: Any, count: int, sysid: int, compid: int, now_s: float) -> list[Outgoing]:
        mtype = st.mission_type
        if st.upload is not None:
            up = st.upload
            if (sysid, compid) != (up.sysid, up.compid):
                return [self._ack(link, sysid, compid, MAV_MISSION_DENIED, mtype)]
            st.upload = None            # the same GCS (system/component, any link) restarts its upload
        if count > st.capacity:
            return [self._ack(link, sysid, compid, MAV_MISSION_NO_SPACE, mtype),
                    self._text(link, MAV_SEVERITY_WARNING, f"Only {st.capacity} items are supported")]
        if not st.atomic and len(st.items) > count:
            del st.items[count:]        # non-atomic: truncated now, whatever happens next
            if st.has_home:
                self.version += 1
        if count == 0:
            if st.atomic:
                st.items = []
            return [self._ack(link, sysid, compid, MAV_MISSION_ACCEPTED, mtype)]
        st.upload = _Upload(link=link, sysid=sysid, compid=compid, request_i=0, request_last=count - 1,
                            last_receive_s=now_s, last_request_s=now_s)
        return [self._request(st)]

    def _on_partial(self, st: _Store, link: Any, msg: Any, sysid: int, compid: int, now_s: float) -> list[Outgoing]:
        start, end = int(msg.start_index), int(msg.end_index)
        n = len(st.items)
        if st.atomic or st.upload is not None or start > n or end > n or end < start or start < 0:
            return [self._text(link, MAV_SEVERITY_WARNING, "Flight plan update rejected"),
                    self._ack(link, sysid, compid, MAV_MISSION_ERROR, st.mission_type)]
        st.upload = _Upload(link=link, sysid=sysid, compid=compid, request_i=start, request_last=end,
                            last_receive_s=now_s, last_request_s=now_s)
        return [self._request(st)]

    def _on_request(self, st: _Store, link: Any, seq: int, sysid: int, compid: int, as_int: bool) -> list[Outgoing]:
        mtype = st.mission_type
        if st.upload is not None:
            return [self._ack(link, sysid, compid, MAV_MISSION_DENIED, mtype)]
        it = self.wire_item(seq, mtype)
        if it is None:
            return [Outgoing(link, "MISSION_COUNT", {"target_system": sysid, "target_component": compid,
                                                     "count": len(st.items), "mission_type": mtype}),
                    self._ack(link, sysid, compid, MAV_MISSION_ERROR, mtype)]
        fields = {"target_system": sysid, "target_component": compid, "seq": it.seq, "frame": it.frame,
                  "command": it.command, "current": it.current, "autocontinue": it.autocontinue,
                  "param1": it.param1, "param2": it.param2, "param3": it.param3, "param4": it.param4,
                  "z": it.z, "mission_type": mtype}
        if as_int:
            fields.update(x=it.x, y=it.y)
            return [Outgoing(link, "MISSION_ITEM_INT", fields)]
        fields.update(x=it.x / 1e7, y=it.y / 1e7)
        return [Outgoing(link, "MISSION_ITEM", fields)]

    def _store_item(self, st: _Store, item: WireItem) -> tuple[int, Optional[WireItem]]:
        if st.mission_type == MAV_MISSION_TYPE_MISSION:
            res, stored = convert_item(item)
            if res == MAV_MISSION_ACCEPTED and stored is not None and stored.command == MAV_CMD_DO_JUMP:
                up = st.upload
                target = int(stored.param1)
                if target == 0 or (target >= len(st.items) and up is not None and target > up.request_last):
                    return MAV_MISSION_ERROR, None
            return res, stored
        params = (item.param1, item.param2, item.param3, item.param4)
        if any(math.isinf(p) for p in params):
            return MAV_MISSION_INVALID_PARAM1 + [math.isinf(p) for p in params].index(True), None
        ok_cmds = FENCE_COMMANDS if st.mission_type == MAV_MISSION_TYPE_FENCE else {MAV_CMD_NAV_RALLY_POINT}
        if item.command not in ok_cmds:
            return MAV_MISSION_UNSUPPORTED, None
        if abs(item.x) > 900_000_000:
            return MAV_MISSION_INVALID_PARAM5_X, None
        if abs(item.y) > 1_800_000_000:
            return MAV_MISSION_INVALID_PARAM6_Y, None
        return MAV_MISSION_ACCEPTED, WireItem(seq=item.seq, frame=item.frame, command=item.command,
                                              param1=item.param1, param2=item.param2, param3=item.param3,
                                              param4=item.param4, x=item.x, y=item.y, z=item.z,
                                              mission_type=st.mission_type)

    def _on_item(self, st: _Store, link: Any, name: str, msg: Any, sysid: int, compid: int,
                 now_s: float) -> list[Outgoing]:
        mtype = st.mission_type
        out: list[Outgoing] = []
        cur = int(getattr(msg, "current", 0))
        if mtype == MAV_MISSION_TYPE_MISSION and cur in (2, 3):
            return out            # guided / change-alt requests: handled by the server
        if name == "MISSION_ITEM":
            x, y = float(msg.x), float(msg.y)
            if not (math.isfinite(x) and abs(x) <= 90.0):
                return [self._ack(link, sysid, compid, MAV_MISSION_INVALID_PARAM5_X, mtype)]
            if not (math.isfinite(y) and abs(y) <= 180.0):
                return [self._ack(link, sysid, compid, MAV_MISSION_INVALID_PARAM6_Y, mtype)]
            # float32 maths, as ArduPilot converts float MISSION_ITEM degrees
            xi, yi = int(float32(float32(x) * float32(1e7))), int(float32(float32(y) * float32(1e7)))
        else:
            xi, yi = int(msg.x), int(msg.y)
        item = WireItem(seq=int(msg.seq), frame=int(msg.frame), command=int(msg.command),
                        param1=float(msg.param1), param2=float(msg.param2), param3=float(msg.param3),
                        param4=float(msg.param4), x=xi, y=yi, z=float(msg.z), current=cur,
                        autocontinue=int(msg.autocontinue), mission_type=mtype)
        up = st.upload
        if up is None:
            return [self._ack(link, sysid, compid, MAV_MISSION_ERROR, mtype)]
        if name == "MISSION_ITEM" and not up.float_warning_sent:
            up.float_warning_sent = True
            out.append(self._text(link, MAV_SEVERITY_WARNING, "got MISSION_ITEM; GCS should send MISSION_ITEM_INT"))
        if item.seq != up.request_i:
            out.append(self._ack(link, sysid, compid, MAV_MISSION_INVALID_SEQUENCE, mtype))
            return out
        if (sysid, compid) != (up.sysid, up.compid):
            out.append(self._ack(link, sysid, compid, MAV_MISSION_DENIED, mtype))
            return out
        up.link = link                  # as ArduPilot: the uploader is known by system/component id
        res, stored = self._store_item(st, item)
        if res == MAV_MISSION_ACCEPTED and stored is not None:
            if st.atomic:
                up.staged.append(stored)
            elif item.seq < len(st.items):
                st.items[item.seq] = stored
            elif item.seq == len(st.items):
                st.items.append(stored)
            else:
                res = MAV_MISSION_ERROR
            if res == MAV_MISSION_ACCEPTED and st.has_home:
                self.version += 1
        if res != MAV_MISSION_ACCEPTED:
            st.upload = None
            out.append(self._ack(link, sysid, compid, res, mtype))
            return out
        up.last_receive_s = now_s
        up.request_i += 1
        if up.request_i > up.request_last:
            st.upload = None
            if st.atomic:
                st.items = list(up.staged)
            if st.has_home:
                out.append(self._text(link, MAV_SEVERITY_INFO, "Flight plan received"))
            out.append(self._ack(link, sysid, compid, MAV_MISSION_ACCEPTED, mtype))
            return out
        up.last_request_s = now_s
        out.append(self._request(st))
        return out

    def update(self, now_s: float) -> list[Outgoing]:
        """Re-request a pending item after ~1 s; cancel an upload after ~8 s without an item."""
        out: list[Outgoing] = []
        for st in self._stores.values():
            up = st.upload
            if up is None:
                continue
            if now_s - up.last_receive_s > UPLOAD_TIMEOUT_S:
                st.upload = None
                out.append(self._text(up.link, MAV_SEVERITY_WARNING, "Mission upload timeout"))
                out.append(self._ack(up.link, up.sysid, up.compid, MAV_MISSION_OPERATION_CANCELLED, st.mission_type))
            elif now_s - up.last_request_s > REREQUEST_S:
                up.last_request_s = now_s
                out.append(self._request(st))
        return out

    def forget_link(self, link: Any) -> None:
        """A link went away: its upload (if any) will time out as ArduPilot's would; nothing else."""
        return None
