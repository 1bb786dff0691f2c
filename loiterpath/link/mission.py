"""Mission protocol client: verified upload, download, clear, set current item, start, progress.

Upload (GCS side of the MAVLink mission protocol): ``MISSION_COUNT``, then every
``MISSION_REQUEST``/``MISSION_REQUEST_INT`` is answered with ``MISSION_ITEM_INT`` for the requested
seq (repeats answered again, any order), until ``MISSION_ACK``. Timeouts and retries follow the spec
(1.5 s for the reply to ``MISSION_COUNT``/``MISSION_REQUEST_LIST``, 0.25 s per mission item, 5
retries, after which the operation is abandoned). Per item, once a few round trips are measured, a
lost message is re-sent sooner (10 x the median round trip, at least 30 ms, at most 0.25 s). Both
directions give up after ``timeout_s * (retries + 1)`` (9 s) without progress, so a short outage
is survived in the verifying download as in the upload:

- no request after ``MISSION_COUNT``: re-send it, up to ``retries`` times;
- no request after an item: re-send that item every ``item_timeout_s`` (up to ``retries`` times),
  except the last one (ArduPilot re-requests it itself; answering a finished upload is an internal
  error there); give up once nothing useful arrived for ``timeout_s * (retries + 1)``;
- all items sent but no ACK for ``timeout_s``: the ACK may be lost, so the verifying download is
  tried at once (a vehicle still receiving refuses it with DENIED, and the upload goes on);
- ``MISSION_ACK(INVALID_SEQUENCE)`` during an upload is recoverable (ArduPilot sends it for a
  duplicate item and keeps the upload open); every other error code ends it with :class:`Rejected`.
  On ArduPilot, an INVALID_SEQUENCE answering an item we re-sent after a timeout means the vehicle
  already holds it and waits for the next one, whose request was lost: that one is sent at once.

An upload is reported successful only after a download reads the same mission back within the
tolerances of the autopilot's storage (:func:`compare_missions`); otherwise :class:`MissionMismatch`.
A late copy of an upload item that reaches ArduPilot after its final ACK is answered with
``MISSION_ACK(ERROR)``; a download ignores such an ACK (and every ACK that cannot answer it) and is
refused only by DENIED/UNSUPPORTED or by error ACKs answering its requests again and again.
ArduPilot truncates its mission on ``MISSION_COUNT`` and stores items as they arrive, so any failure
after that point sets ``mission_may_be_partial``; PX4 swaps missions only when an upload completes.
"""

from __future__ import annotations

import collections
import logging
import math
import re
import time
from dataclasses import dataclass, field
from typing import Optional

from ..errors import InputError
from ..mission.items import (
    MAV_CMD_CONDITION_DELAY,
    MAV_CMD_CONDITION_DISTANCE,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_DO_JUMP,
    MAV_CMD_DO_SET_MISSION_CURRENT,
    MAV_CMD_MISSION_START,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LOITER_TO_ALT,
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_MISSION_ACCEPTED,
    MAV_MISSION_DENIED,
    MAV_MISSION_INVALID_SEQUENCE,
    MAV_MISSION_NO_SPACE,
    MAV_MISSION_OPERATION_CANCELLED,  # noqa: F401  (part of this module's names)
    MAV_MISSION_TYPE_MISSION,
    MAV_MISSION_UNSUPPORTED,
    NON_INT_FRAME,
    Mission,
    MissionItem,
    check_items,
)
from ..mission.quantize import float32
from ..progress import ProgressCallback
from .command import MAV_RESULT_ACCEPTED, command_long, no_answer_hint
from .connection import MAVLINK, Link
from .errors import (CommandRejected, LinkLost, MissionMismatch, Rejected, Timeout)

log = logging.getLogger(__name__)

# ArduPilot returns the non-INT frame numbers on download.
DOWNLOAD_FRAME = NON_INT_FRAME
# Commands whose position ArduPilot stores (the others come back with zero position).
_AP_LOCATION_CMDS = frozenset({16, 17, 18, 19, 21, 22, 30, 31, 82, 84, 85, 94, 179, 195, 201})
_MISSION_MEANING = {
    1: "generic error", 2: "coordinate frame not supported", 3: "command not supported",
    4: "mission too long for the vehicle's storage", 5: "invalid mission item",
    6: "param1 invalid", 7: "param2 invalid", 8: "param3 invalid", 9: "param4 invalid",
    10: "x / latitude invalid", 11: "y / longitude invalid", 12: "z / altitude invalid",
    13: "item out of sequence", 14: "not accepting missions now",
    15: "operation cancelled (the vehicle timed out waiting for the next item)",
}


def mission_result_name(code: int) -> str:
    """MAVLink name of a MAV_MISSION_RESULT code (``MAV_MISSION_NO_SPACE`` ...)."""
    entry = MAVLINK.enums["MAV_MISSION_RESULT"].get(int(code))
    return entry.name if entry is not None else f"MAV_MISSION_RESULT {code}"


def describe_result(code: int) -> str:
    meaning = _MISSION_MEANING.get(int(code))
    return f"{mission_result_name(code)}" + (f" ({meaning})" if meaning else "")


# ----------------------------------------------------------------------------- conversions
def item_to_message(link: Link, item: MissionItem, seq: int):
    """MISSION_ITEM_INT for ``item`` at ``seq`` (lat/lon as round(deg * 1e7))."""
    return link.mav.mission_item_int_encode(
        link.target_system, link.target_component, seq, int(item.frame), int(item.command),
        1 if item.current else 0, 1 if item.autocontinue else 0,
        float(item.param1), float(item.param2), float(item.param3), float(item.param4),
        item.lat_e7, item.lon_e7, float(item.alt_m), MAV_MISSION_TYPE_MISSION)


def item_from_message(msg) -> MissionItem:
    """MissionItem from a downloaded MISSION_ITEM_INT (or legacy float MISSION_ITEM)."""
    if msg.get_type() == "MISSION_ITEM_INT":
        lat, lon = msg.x / 1e7, msg.y / 1e7
    else:
        lat, lon = float(msg.x), float(msg.y)
    return MissionItem(command=int(msg.command), frame=int(msg.frame), param1=float(msg.param1),
                       param2=float(msg.param2), param3=float(msg.param3), param4=float(msg.param4),
                       lat_deg=lat, lon_deg=lon, alt_m=float(msg.z),
                       autocontinue=bool(msg.autocontinue), current=bool(msg.current))


def _mission_for(link: Link, items) -> Mission:
    return Mission(items=tuple(items), autopilot="ardupilot" if link.autopilot == "ardupilot" else "px4")


def check_conventions(link: Link, mission: Mission) -> None:
    """InputError when ``mission`` follows another autopilot's home-item convention than ``link``'s."""
    vehicle_home = link.autopilot == "ardupilot"
    if mission.has_home != vehicle_home:
        built = "ArduPilot (home placeholder at seq 0)" if mission.has_home else "PX4 (no home item)"
        have = "ArduPilot" if vehicle_home else ("PX4" if link.autopilot == "px4" else "a non-ArduPilot autopilot")
        want = "ardupilot" if vehicle_home else "px4"
        raise InputError(f"the mission was built for {built} but the vehicle is {have}: "
                         f"rebuild it with autopilot={want!r}")


# ----------------------------------------------------------------------------- comparison
def _same_float(a: float, b: float, tol: float = 0.0) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    a32, b32 = float32(a), float32(b)
    return abs(a32 - b32) <= max(tol, 1e-6 * max(1.0, abs(a32)))


def _trunc(v: float, lo: int, hi: int) -> int:
    if not math.isfinite(v):
        return lo
    return int(min(max(math.trunc(v), lo), hi))


def _ap_radius_options(r: float) -> set[float]:
    """|param3| values ArduPilot may store for a LOITER_TURNS radius r (whole m <= 255, else 10 m)."""
    r = abs(r)
    if r <= 255.0:
        return {float(math.trunc(r)), float(min(round(r), 255))}
    r = min(r, 2550.0)
    return {float(math.trunc(r / 10.0) * 10), float(round(r / 10.0) * 10)}


def _same_sign(sent: float, got: float) -> bool:
    """Same loiter direction: a negative radius is counter-clockwise, any other clockwise."""
    return (sent < 0) == (got < 0)


def _ap_param_diffs(s: MissionItem, g: MissionItem) -> list[str]:
    """Differences in params, given how ArduPlane stores each command."""
    out: list[str] = []
    c = s.command

    def want(name: str, ok: bool, expected, got) -> None:
        if not ok:
            out.append(f"{name} sent {expected!r} stored {got!r}")

    if c == MAV_CMD_NAV_WAYPOINT:  # acceptance radius / pass-by in whole metres <= 255
        want("param2", g.param2 == _trunc(s.param2, 0, 255), s.param2, g.param2)
        want("param3", g.param3 == _trunc(s.param3, 0, 255), s.param3, g.param3)
    elif c == MAV_CMD_NAV_LOITER_UNLIM:  # signed radius, whole metres
        want("param3", abs(g.param3) == _trunc(abs(s.param3), 0, 65535)
             and (g.param3 == 0 or _same_sign(s.param3, g.param3)), s.param3, g.param3)
    elif c == MAV_CMD_NAV_LOITER_TURNS:  # turns uint8, quantised signed radius, tangent-exit flag
        turns_ok = g.param1 == _trunc(s.param1, 0, 255) or (  # master keeps 0 < turns < 1 in 1/256 steps
            0.0 < s.param1 < 1.0 and 0.0 <= s.param1 - g.param1 < 1.0 / 256.0 + 1e-6)
        want("param1 (turns)", turns_ok, s.param1, g.param1)
        rad_ok = abs(g.param3) in _ap_radius_options(s.param3) and (g.param3 == 0 or _same_sign(s.param3, g.param3))
        want("param3 (radius)", rad_ok, s.param3, g.param3)
        want("param4 (exit)", (g.param4 > 0) == (s.param4 > 0), s.param4, g.param4)
    elif c == MAV_CMD_NAV_LOITER_TIME:  # seconds uint16, direction (radius may be dropped), exit flag
        want("param1 (time)", g.param1 == _trunc(s.param1, 0, 65535) or _same_float(g.param1, s.param1),
             s.param1, g.param1)
        want("param3 (direction)", _same_sign(s.param3, g.param3), s.param3, g.param3)
        want("param4 (exit)", (g.param4 > 0) == (s.param4 > 0), s.param4, g.param4)
    elif c == MAV_CMD_NAV_RETURN_TO_LAUNCH:
        pass
    elif c == MAV_CMD_NAV_LAND:  # abort altitude, yaw direction sign
        want("param1", g.param1 == _trunc(s.param1, 0, 65535), s.param1, g.param1)
        want("param4", _same_sign(s.param4, g.param4), s.param4, g.param4)
    elif c == MAV_CMD_NAV_TAKEOFF:  # minimum pitch
        want("param1", g.param1 == _trunc(s.param1, 0, 65535), s.param1, g.param1)
    elif c == MAV_CMD_NAV_LOITER_TO_ALT:  # signed radius in param2, exit flag
        want("param2 (radius)", abs(g.param2) == _trunc(abs(s.param2), 0, 65535)
             and (g.param2 == 0 or _same_sign(s.param2, g.param2)), s.param2, g.param2)
        want("param4 (exit)", (g.param4 > 0) == (s.param4 > 0), s.param4, g.param4)
    elif c in (MAV_CMD_CONDITION_DELAY, MAV_CMD_CONDITION_DISTANCE):
        want("param1", _same_float(s.param1, g.param1), s.param1, g.param1)
    elif c == MAV_CMD_DO_JUMP:
        want("param1", g.param1 == _trunc(s.param1, 0, 65535), s.param1, g.param1)
        want("param2", g.param2 == _trunc(s.param2, -32768, 32767), s.param2, g.param2)
    elif c == MAV_CMD_DO_CHANGE_SPEED:
        want("param1", g.param1 == _trunc(s.param1, 0, 255), s.param1, g.param1)
        want("param2", _same_float(s.param2, g.param2), s.param2, g.param2)
        want("param3", abs(g.param3 - _trunc(s.param3, -128, 127)) <= 1, s.param3, g.param3)
    else:
        for i, (a, b) in enumerate(zip(s.params, g.params), start=1):
            want(f"param{i}", _same_float(a, b), a, b)
    return out


# How PX4 stores params 1-4 of an item with a position (src/modules/mavlink/mavlink_mission.cpp, read
# to learn the rules): "keep" float32, "flag" 0/1 (> 0), "yaw" via radians wrapped to [0, 2 pi),
# "drop" not stored (reads back 0). Items in MAV_FRAME_MISSION keep all numbers (DO_JUMP's integers).
_PX4_POSITIONAL = {
    MAV_CMD_NAV_WAYPOINT: ("keep", "keep", "drop", "yaw"),
    MAV_CMD_NAV_LOITER_UNLIM: ("drop", "drop", "keep", "yaw"),
    MAV_CMD_NAV_LOITER_TIME: ("keep", "flag", "keep", "flag"),
    MAV_CMD_NAV_LAND: ("drop", "keep", "drop", "yaw"),
    MAV_CMD_NAV_TAKEOFF: ("drop", "drop", "drop", "yaw"),
    MAV_CMD_NAV_LOITER_TO_ALT: ("flag", "keep", "drop", "flag"),
    84: ("drop", "drop", "drop", "yaw"),   # NAV_VTOL_TAKEOFF
    85: ("drop", "drop", "drop", "yaw"),   # NAV_VTOL_LAND
    MAV_CMD_NAV_LOITER_TURNS: ("keep", "keep", "keep", "flag"),   # refused by PX4; kept for old firmware
}
_POSITION_FRAMES = frozenset({0, 3, 5, 6})


def _px4_param_diffs(s: MissionItem, g: MissionItem) -> list[str]:
    out = []
    rules = _PX4_POSITIONAL.get(s.command, ("keep",) * 4) if s.frame in _POSITION_FRAMES else ("keep",) * 4
    if s.command == MAV_CMD_DO_JUMP and s.frame not in _POSITION_FRAMES:
        rules = ("int", "int", "keep", "keep")
    for i, (a, b, rule) in enumerate(zip(s.params, g.params, rules), start=1):
        if rule == "drop":      # not stored: reads back 0 (or as sent, on firmware that keeps it)
            ok = b == 0.0 or _same_float(a, b)
        elif rule == "flag":
            ok = (a > 0) == (b > 0)
        elif rule == "yaw" and math.isfinite(a) and math.isfinite(b):
            ok = abs(((a - b) + 180.0) % 360.0 - 180.0) <= 1e-3
        elif rule == "int":
            ok = math.isfinite(a) and b == float(math.trunc(a))
        else:
            ok = _same_float(a, b)
        if not ok:
            out.append(f"param{i} sent {a!r} stored {b!r}")
    return out


def compare_items(sent: MissionItem, got: MissionItem, autopilot: str) -> list[str]:
    """Differences between a sent item and the stored one, beyond the storage's tolerance."""
    if sent.command != got.command:
        return [f"command sent {sent.command} stored {got.command}"]
    out: list[str] = []
    has_location = sent.command in _AP_LOCATION_CMDS if autopilot == "ardupilot" else True
    if has_location:
        if DOWNLOAD_FRAME.get(sent.frame, sent.frame) != DOWNLOAD_FRAME.get(got.frame, got.frame):
            out.append(f"frame sent {sent.frame} stored {got.frame}")
        if abs(sent.lat_e7 - got.lat_e7) > 1:
            out.append(f"latitude sent {sent.lat_deg:.7f} stored {got.lat_deg:.7f}")
        if abs(sent.lon_e7 - got.lon_e7) > 1:
            out.append(f"longitude sent {sent.lon_deg:.7f} stored {got.lon_deg:.7f}")
        if not (math.isfinite(got.alt_m) and abs(float32(sent.alt_m) - got.alt_m) <= 0.011):
            out.append(f"altitude sent {sent.alt_m:.2f} stored {got.alt_m:.2f}")
    out += _ap_param_diffs(sent, got) if autopilot == "ardupilot" else _px4_param_diffs(sent, got)
    return out


def compare_missions(sent: Mission, stored: Mission) -> list[str]:
    """Every difference between the uploaded and the downloaded mission (home item 0 not compared)."""
    a, b = sent.nav_items, stored.nav_items
    offset = 1 if sent.has_home else 0
    out: list[str] = []
    if len(a) != len(b):
        out.append(f"the vehicle holds {len(b)} item(s) after home, {len(a)} were sent"
                   if sent.has_home else f"the vehicle holds {len(b)} item(s), {len(a)} were sent")
    for i, (s, g) in enumerate(zip(a, b)):
        for d in compare_items(s, g, sent.autopilot):
            out.append(f"item {i + offset}: {d}")
    return out


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class UploadResult:
    """What an upload did. ``verified`` is True only when a download matched the mission sent.

    Times in seconds (monotonic clock). ``requests`` counts item requests answered (repeats
    included), ``resent`` the items and counts re-sent after a timeout.
    """

    count: int
    verified: bool
    upload_s: float
    verify_s: float
    requests: int
    repeated_requests: int
    resent: int
    ack_received: bool
    autopilot: str
    stored: Optional[Mission] = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def total_s(self) -> float:
        return self.upload_s + self.verify_s


def _is_mission_msg(link: Link, msg) -> bool:
    return getattr(msg, "mission_type", 0) == MAV_MISSION_TYPE_MISSION and link.addressed_to_me(msg)


def _partial(link: Link, count_may_have_arrived: bool) -> bool:
    return link.autopilot != "px4" and count_may_have_arrived


def _silence_error(link: Link, what: str, waited: float, partial: bool, note: bool, *, extra: str = ""):
    if link.silence_s() >= waited:
        return LinkLost(f"lost link: nothing heard from the vehicle for {link.silence_s():.1f} s {what}"
                        f"{extra}", mission_may_be_partial=partial, mission_note=partial if note else None)
    return Timeout(f"the vehicle stopped answering {what} ({waited:.1f} s without a reply)"
                   f"{extra}{no_answer_hint(link)}", mission_may_be_partial=partial,
                   mission_note=partial if note else None)


ADAPTIVE_MIN_S = 0.03
ADAPTIVE_FACTOR = 10.0


class _RoundTrips:
    """Recent item round trips (s). The re-send interval adapts to the link: ``10 x`` the median,
    at least 30 ms and never more than the spec's item timeout. Give-up times stay the spec's."""

    def __init__(self, cap_s: float):
        self.cap_s = cap_s
        self.samples: collections.deque = collections.deque(maxlen=16)

    def add(self, dt: float) -> None:
        if dt >= 0:
            self.samples.append(dt)

    def interval(self) -> float:
        if len(self.samples) < 3:
            return self.cap_s
        med = sorted(self.samples)[len(self.samples) // 2]
        return min(self.cap_s, max(ADAPTIVE_MIN_S, ADAPTIVE_FACTOR * med))


def _verify_failed(link: Link, exc: Exception) -> Exception:
    partial = _partial(link, True)
    if isinstance(exc, Rejected):
        return Rejected(f"upload could not be verified: {exc}", code=exc.code, code_name=exc.code_name,
                        mission_may_be_partial=partial, mission_note=partial)
    return type(exc)(f"upload could not be verified: {exc}", mission_may_be_partial=partial,
                     mission_note=partial)


# ----------------------------------------------------------------------------- upload
_CAPACITY_TEXT = re.compile(r"Only (\d+) items are supported")


def _storage_capacity(link: Link, wait_s: float) -> Optional[int]:
    """The item capacity ArduPilot names in the STATUSTEXT it sends with MISSION_ACK(NO_SPACE)
    ("Only N items are supported"), waiting up to ``wait_s`` for it; None when not said."""
    def said() -> Optional[int]:
        for text in reversed(link.recent_statustext()[-4:]):
            m = _CAPACITY_TEXT.search(text)
            if m:
                return int(m.group(1))
        return None

    found = said()
    if found is None and wait_s > 0:
        link.recv_match("STATUSTEXT", wait_s, condition=lambda m: _CAPACITY_TEXT.search(str(m.text)) is not None)
        found = said()
    return found


def _storage_not_ready(link: Link, capacity: Optional[int]) -> bool:
    """NO_SPACE that means "not yet": ArduPilot answers every MISSION_COUNT so (capacity 0) for about a
    second after boot, until its mission storage is initialised."""
    return capacity == 0 or (capacity is None and link.autopilot == "ardupilot")


def upload(link: Link, mission: Mission, *, timeout_s: float = 1.5, item_timeout_s: float = 0.25,
           retries: int = 5, progress: Optional[ProgressCallback] = None,
           verify: bool = True, not_ready_s: float = 5.0) -> UploadResult:
    """Upload ``mission`` and (``verify=True``, the default) read it back and compare.

    ``not_ready_s``: how long (wall-clock s from the call) a vehicle whose mission storage is not
    ready yet (ArduPilot right after boot: NO_SPACE, "Only 0 items are supported") is waited for,
    re-sending MISSION_COUNT; 0 disables the wait. A NO_SPACE naming a real capacity is final at once.

    Raises :class:`Rejected` (error MISSION_ACK, named), :class:`Timeout`/:class:`LinkLost`,
    :class:`MissionMismatch`; each carries ``mission_may_be_partial``. ``InputError`` when the
    mission's home convention does not match the vehicle's autopilot.
    """
    check_conventions(link, mission)
    check_items(mission)  # before MISSION_COUNT: an item the wire cannot carry must not truncate the vehicle's
    if timeout_s <= 0 or item_timeout_s <= 0 or retries < 0 or not not_ready_s >= 0:
        raise InputError("timeouts must be > 0 s, not_ready_s >= 0 and retries >= 0")
    count = len(mission.items)
    item_timeout_s = min(item_timeout_s, timeout_s)
    stall_limit = timeout_s * (retries + 1)
    messages = [item_to_message(link, it, i) for i, it in enumerate(mission.items)]
    answered: set[int] = set()  # seqs sent at least once (on request, or after INVALID_SEQUENCE)
    requests = repeats = resent = 0
    count_tries = 0
    got_request = False
    ack_received = False
    last_sent: Optional[int] = None
    resends_of_last = 0
    probing: Optional[int] = None  # the item re-sent after a timeout, until the vehicle reacts
    rtts = _RoundTrips(item_timeout_s)
    t_last_send = 0.0
    early_checks = 0
    stored: Optional[Mission] = None
    verify_s = 0.0
    verify_progress = (None if progress is None else (lambda d, t, w: progress(d, t, "verifying (download)")))
    notes: list[str] = []
    not_ready_noted = False
    t0 = time.monotonic()

    def send_count() -> None:
        link.send(link.mav.mission_count_encode(link.target_system, link.target_component, count,
                                                MAV_MISSION_TYPE_MISSION))

    send_count()
    last_progress = time.monotonic()
    next_resend = last_progress + timeout_s
    if progress is not None:
        progress(0, count, "uploading mission")
    while True:
        now = time.monotonic()
        msg = link.recv_match(("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"),
                              max(next_resend - now, 0.0), condition=lambda m: _is_mission_msg(link, m))
        now = time.monotonic()
        if msg is None:
            if not got_request:
                if count_tries >= retries:
                    raise _silence_error(link, f"after MISSION_COUNT ({count_tries + 1} tries)",
                                         timeout_s * (count_tries + 1), _partial(link, True), True)
                count_tries += 1
                send_count()
                next_resend = now + timeout_s
                continue
            if (len(answered) == count and verify and early_checks < retries
                    and now - last_progress >= timeout_s * (early_checks + 1)):
                # Every item went out and the vehicle is quiet: the ACK may be lost. A download tells
                # (ArduPilot refuses it with DENIED while it still waits for an item).
                early_checks += 1
                t_check = time.monotonic()
                try:
                    stored = download(link, timeout_s=timeout_s, item_timeout_s=item_timeout_s,
                                      retries=retries, progress=verify_progress)
                except Rejected as exc:
                    if exc.code != 14:
                        raise _verify_failed(link, exc) from exc
                    next_resend = time.monotonic() + rtts.interval()
                    continue
                except Timeout as exc:
                    raise _verify_failed(link, exc) from exc
                verify_s = time.monotonic() - t_check
                notes.append("no MISSION_ACK after the last item; the upload was verified by download")
                break
            if now - last_progress >= stall_limit:
                where = (f"after item {last_sent} of {count}" if len(answered) < count
                         else "with the final MISSION_ACK")
                if len(answered) == count and verify and stored is None:
                    notes.append("no MISSION_ACK after the last item; result decided by download")
                    break
                raise _silence_error(link, where, now - last_progress, _partial(link, True), True)
            if last_sent is not None and last_sent != count - 1 and resends_of_last < 4 * (retries + 1):
                link.send(messages[last_sent])
                t_last_send = 0.0  # no round-trip sample from a re-sent item
                resends_of_last += 1
                resent += 1
                probing = last_sent
            next_resend = now + rtts.interval()
            continue
        mtype = msg.get_type()
        if mtype == "MISSION_ACK":
            code = int(msg.type)
            if code == MAV_MISSION_ACCEPTED:
                if len(answered) == count:
                    ack_received = True
                    break
                log.info("ignoring MISSION_ACK(ACCEPTED) before all items were sent")
                continue
            if code == MAV_MISSION_NO_SPACE and not got_request:
                capacity = _storage_capacity(link, min(0.2, timeout_s))
                waited = time.monotonic() - t0
                if _storage_not_ready(link, capacity) and waited < not_ready_s:
                    if not not_ready_noted:
                        notes.append("the vehicle's mission storage was not ready yet (NO_SPACE"
                                     + (", 'Only 0 items are supported'" if capacity == 0 else "")
                                     + "); MISSION_COUNT re-sent until it was")
                        not_ready_noted = True
                    link.recv_match("HEARTBEAT", min(0.2, not_ready_s - waited))  # pace the retries
                    send_count()
                    next_resend = time.monotonic() + timeout_s
                    continue
                if capacity is not None and capacity > 0:
                    real = count - 1 if link.autopilot == "ardupilot" else count
                    raise Rejected(f"upload rejected by the vehicle in reply to MISSION_COUNT: "
                                   f"{describe_result(code)}: it holds at most {capacity} items, this "
                                   f"mission has {real}", code=code, code_name=mission_result_name(code),
                                   mission_may_be_partial=False, mission_note=False)
                if _storage_not_ready(link, capacity):
                    raise Rejected(f"upload rejected by the vehicle in reply to MISSION_COUNT: "
                                   f"{describe_result(code)}, still after {waited:.1f} s (its mission "
                                   f"storage never became ready)", code=code,
                                   code_name=mission_result_name(code), mission_may_be_partial=False,
                                   mission_note=False)
            if code == MAV_MISSION_INVALID_SEQUENCE:
                log.debug("vehicle reported an out-of-sequence item (recoverable)")
                nxt = None if probing is None else probing + 1
                probing = None
                if (link.autopilot == "ardupilot" and nxt is not None and nxt < count - 1
                        and nxt not in answered):
                    # ArduPilot stores items strictly in order and answers a re-sent item it already
                    # holds with INVALID_SEQUENCE: it is waiting for the next one (whose request was
                    # lost). Send that one now instead of waiting for its ~1 s re-request. Never the
                    # last item: an item after a finished upload is an internal error there.
                    link.send(messages[nxt])
                    answered.add(nxt)
                    resent += 1
                    last_sent, resends_of_last, t_last_send = nxt, 0, 0.0
                    next_resend = time.monotonic() + rtts.interval()
                continue
            where = (f"at item {last_sent}" if got_request else "in reply to MISSION_COUNT")
            partial = _partial(link, got_request or count_tries > 0)
            raise Rejected(f"upload rejected by the vehicle {where}: {describe_result(code)}"
                           + (" (vehicle is armed)" if code == MAV_MISSION_DENIED and link.armed else ""),
                           code=code, code_name=mission_result_name(code),
                           seq=last_sent if got_request else None,
                           mission_may_be_partial=partial, mission_note=partial)
        seq = int(msg.seq)
        probing = None
        if seq >= count:
            log.warning("vehicle requested item %d of a %d-item upload; ignored", seq, count)
            continue
        got_request = True
        requests += 1
        if seq in answered:
            repeats += 1
        if last_sent is not None and seq == last_sent + 1 and t_last_send > 0:
            rtts.add(now - t_last_send)
        link.send(messages[seq])
        t_last_send = time.monotonic() if seq not in answered else 0.0
        answered.add(seq)
        if seq != last_sent:
            resends_of_last = 0
        last_sent = seq
        last_progress = now
        next_resend = now + rtts.interval()
        if progress is not None:
            progress(len(answered), count, "uploading mission")
    upload_s = time.monotonic() - t0 - verify_s  # an early verifying download is counted as verify
    if not verify:
        return UploadResult(count=count, verified=False, upload_s=upload_s, verify_s=0.0,
                            requests=requests, repeated_requests=repeats, resent=resent,
                            ack_received=ack_received, autopilot=link.autopilot, notes=tuple(notes))
    if stored is None:
        t1 = time.monotonic()
        try:
            stored = download(link, timeout_s=timeout_s, item_timeout_s=item_timeout_s, retries=retries,
                              progress=verify_progress)
        except (Rejected, Timeout) as exc:
            raise _verify_failed(link, exc) from exc
        verify_s = time.monotonic() - t1
    diffs = compare_missions(mission, stored)
    if diffs:
        raise MissionMismatch(diffs, count_sent=count, count_stored=len(stored.items))
    return UploadResult(count=count, verified=True, upload_s=upload_s, verify_s=verify_s,
                        requests=requests, repeated_requests=repeats, resent=resent,
                        ack_received=ack_received, autopilot=link.autopilot, stored=stored,
                        notes=tuple(notes))


# ----------------------------------------------------------------------------- download
class _DownloadAcks:
    """Tells a download's genuine refusals from the MISSION_ACKs that cannot belong to it.

    What ArduPilot sends (libraries/GCS_MAVLink: GCS_Common.cpp, MissionItemProtocol*.cpp): it answers
    ``MISSION_REQUEST_LIST`` with ``MISSION_COUNT``, or ``DENIED`` while an upload is in progress
    (``UNSUPPORTED`` for a mission type it does not keep); ``MISSION_REQUEST_INT`` with the item,
    ``DENIED`` while an upload is in progress, or ``ERROR`` (seq beyond the mission, after a
    ``MISSION_COUNT`` giving the real size; an item it cannot read). And it answers every
    ``MISSION_ITEM(_INT)`` that arrives outside an upload with ``ERROR``: a late (reordered or
    duplicated) copy of an upload item that reaches the vehicle after its final ``MISSION_ACK`` makes
    an ``ERROR`` that may reach a download at any moment. So:

    - an ACK of another mission type, ``ACCEPTED`` or ``INVALID_SEQUENCE``: never a refusal, ignored;
    - ``DENIED`` / ``UNSUPPORTED``: the download is refused, at once;
    - any other code refuses the download only if it answers one of our requests. One arriving while
      no request of ours is unanswered (before the first, or a second one for the same request) cannot;
      one that may answer a request is counted, and the download is refused when ``limit`` requests in
      a row were answered so without progress: a refusing vehicle answers every re-sent request the
      same way, a stray item makes one ``ERROR`` per copy, and the awaited answer proves it stray.
    """

    def __init__(self, limit: int):
        self.limit = limit
        self.unanswered = 0      # requests sent since the last progress, not paired with an error ACK
        self.refusals = 0        # requests since the last progress answered (it seems) by an error ACK
        self.last_code: Optional[int] = None

    def sent(self) -> None:
        self.unanswered += 1

    def progress(self, what: str) -> None:
        if self.refusals:
            log.debug("the vehicle answered the %s request: the MISSION_ACK(%s) before it was not a "
                      "refusal (most likely its answer to a late upload item)", what,
                      mission_result_name(self.last_code))
        self.unanswered = self.refusals = 0

    def check(self, link: Link, msg, what: str) -> None:
        """Raise :class:`Rejected` if ``msg`` (a MISSION_ACK) refuses the download; else log and return."""
        code = int(msg.type)
        mission_type = int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION) or 0)
        name = mission_result_name(code)
        if mission_type != MAV_MISSION_TYPE_MISSION:
            log.debug("download: ignoring MISSION_ACK(%s) of mission_type %d", name, mission_type)
            return
        if code in (MAV_MISSION_ACCEPTED, MAV_MISSION_INVALID_SEQUENCE):
            log.debug("download: ignoring MISSION_ACK(%s), a stale acknowledgement of an earlier operation",
                      name)
            return
        if code in (MAV_MISSION_DENIED, MAV_MISSION_UNSUPPORTED):
            raise Rejected(f"download refused by the vehicle: {describe_result(code)}"
                           + (" (vehicle is armed)" if code == MAV_MISSION_DENIED and link.armed else ""),
                           code=code, code_name=name)
        self.last_code = code
        if self.unanswered <= 0:
            log.debug("download: ignoring MISSION_ACK(%s) while waiting for %s: no request of ours is left "
                      "to answer (the vehicle's answer to a late upload item)", name, what)
            return
        self.unanswered -= 1
        self.refusals += 1
        if self.refusals >= self.limit:
            raise Rejected(f"download refused by the vehicle: {describe_result(code)} "
                           f"({self.refusals} requests in a row for {what} answered so)",
                           code=code, code_name=name)
        log.debug("download: MISSION_ACK(%s) while waiting for %s, taken for the answer to a late upload "
                  "item until the vehicle answers %d request(s) in a row so", name, what, self.limit)

    def give_up(self, silence: Exception, what: str) -> Exception:
        """The error when the wait for ``what`` ran out: :class:`Rejected` if every request sent for it
        was answered by an error ACK (with few retries the limit is not reached), else ``silence``."""
        if self.refusals and self.unanswered == 0 and self.last_code is not None:
            code = self.last_code
            return Rejected(f"download refused by the vehicle: {describe_result(code)} "
                            f"(every request for {what} answered so)",
                            code=code, code_name=mission_result_name(code))
        return silence

    def note(self) -> str:
        if self.last_code is None:
            return ""
        name = mission_result_name(self.last_code)
        return f"; MISSION_ACK({name}) seen and taken for a stray item's answer"


def download(link: Link, *, timeout_s: float = 1.5, item_timeout_s: float = 0.25, retries: int = 5,
             progress: Optional[ProgressCallback] = None) -> Mission:
    """Read the vehicle's mission (ArduPilot: item 0 is its home). Ends with MISSION_ACK(ACCEPTED).

    A MISSION_ACK that cannot be the vehicle's answer to this download (another mission type, a stale
    ACCEPTED, the ERROR with which ArduPilot answers a late upload item) is ignored, see
    :class:`_DownloadAcks`; a refusal raises :class:`Rejected`, silence :class:`Timeout`/:class:`LinkLost`.
    """
    item_timeout_s = min(item_timeout_s, timeout_s)
    acks = _DownloadAcks(limit=max(3, retries + 1))

    def for_us(m) -> bool:  # an ACK of another mission type is let through to be logged and ignored
        return link.addressed_to_me(m) and (
            m.get_type() == "MISSION_ACK" or getattr(m, "mission_type", 0) == MAV_MISSION_TYPE_MISSION)

    count: Optional[int] = None
    for attempt in range(retries + 1):
        link.send(link.mav.mission_request_list_encode(link.target_system, link.target_component,
                                                       MAV_MISSION_TYPE_MISSION))
        acks.sent()
        deadline = time.monotonic() + timeout_s
        while count is None:
            msg = link.recv_match(("MISSION_COUNT", "MISSION_ACK"), max(deadline - time.monotonic(), 0.0),
                                  condition=for_us)
            if msg is None:
                break
            if msg.get_type() == "MISSION_ACK":
                acks.check(link, msg, "MISSION_COUNT")
                continue
            count = int(msg.count)
            acks.progress("MISSION_REQUEST_LIST")
        if count is not None:
            break
    if count is None:
        silence = _silence_error(link, "to MISSION_REQUEST_LIST (download)", timeout_s * (retries + 1),
                                 False, False, extra=acks.note())
        raise acks.give_up(silence, "MISSION_COUNT")
    items: list[MissionItem] = []
    if progress is not None:
        progress(0, count, "downloading mission")
    rtts = _RoundTrips(item_timeout_s)
    give_up_s = timeout_s * (retries + 1)  # the same stall budget as an upload's
    for seq in range(count):
        got = None
        t_first = time.monotonic()
        attempt = 0
        while got is None and (attempt <= retries or time.monotonic() - t_first < give_up_s):
            t_req = time.monotonic()
            link.send(link.mav.mission_request_int_encode(link.target_system, link.target_component,
                                                          seq, MAV_MISSION_TYPE_MISSION))
            acks.sent()
            deadline = t_req + rtts.interval()
            while got is None:
                msg = link.recv_match(("MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"),
                                      max(deadline - time.monotonic(), 0.0), condition=for_us)
                if msg is None:
                    break
                if msg.get_type() == "MISSION_ACK":
                    acks.check(link, msg, f"item {seq}")
                    continue
                if int(msg.seq) == seq:
                    got = msg
                    acks.progress(f"item {seq}")
                    if attempt == 0:
                        rtts.add(time.monotonic() - t_req)
            attempt += 1
        if got is None:
            silence = _silence_error(link, f"to the request for item {seq} of {count} (download)",
                                     give_up_s, False, False, extra=acks.note())
            raise acks.give_up(silence, f"item {seq}")
        items.append(item_from_message(got))
        if progress is not None:
            progress(seq + 1, count, "downloading mission")
    link.send(link.mav.mission_ack_encode(link.target_system, link.target_component,
                                          MAV_MISSION_ACCEPTED, MAV_MISSION_TYPE_MISSION))
    return _mission_for(link, items)


# ----------------------------------------------------------------------------- clear / current / start
def clear(link: Link, *, timeout_s: float = 1.5, retries: int = 5) -> None:
    """MISSION_CLEAR_ALL, waiting for MISSION_ACK(ACCEPTED). Raises Rejected / Timeout."""
    for attempt in range(retries + 1):
        link.send(link.mav.mission_clear_all_encode(link.target_system, link.target_component,
                                                    MAV_MISSION_TYPE_MISSION))
        deadline = time.monotonic() + timeout_s
        while True:
            msg = link.recv_match("MISSION_ACK", max(deadline - time.monotonic(), 0.0),
                                  condition=lambda m: _is_mission_msg(link, m))
            if msg is None:
                break
            code = int(msg.type)
            if code == MAV_MISSION_ACCEPTED:
                return
            if code == MAV_MISSION_INVALID_SEQUENCE:
                continue
            raise Rejected(f"clearing the mission was refused: {describe_result(code)}",
                           code=code, code_name=mission_result_name(code))
    raise _silence_error(link, "to MISSION_CLEAR_ALL", timeout_s * (retries + 1), False, False)


def set_current(link: Link, seq: int, *, timeout_s: float = 1.5, retries: int = 3) -> None:
    """Make ``seq`` the current mission item (MAV_CMD_DO_SET_MISSION_CURRENT, else MISSION_SET_CURRENT).

    Succeeds on an ACCEPTED COMMAND_ACK, or (legacy path) on a MISSION_CURRENT showing ``seq``.
    """
    try:
        command_long(link, MAV_CMD_DO_SET_MISSION_CURRENT, (seq,), timeout_s=timeout_s, retries=retries,
                     what=f"set current mission item {seq}")
        return
    except CommandRejected as exc:
        if exc.code != 3:  # anything but UNSUPPORTED is a real refusal
            raise
        log.info("MAV_CMD_DO_SET_MISSION_CURRENT unsupported; using MISSION_SET_CURRENT")
    for attempt in range(retries + 1):
        link.send(link.mav.mission_set_current_encode(link.target_system, link.target_component, seq))
        msg = link.recv_match("MISSION_CURRENT", timeout_s, condition=lambda m: int(m.seq) == seq)
        if msg is not None:
            return
    raise _silence_error(link, f"to MISSION_SET_CURRENT({seq})", timeout_s * (retries + 1), False, False)


def start_mission(link: Link, first: int = 0, last: int = 0, *, timeout_s: float = 1.5,
                  retries: int = 3) -> None:
    """MAV_CMD_MISSION_START (300) from item ``first`` to ``last`` (0, 0 = whole mission)."""
    command_long(link, MAV_CMD_MISSION_START, (first, last), timeout_s=timeout_s, retries=retries,
                 what="start mission")


@dataclass(frozen=True)
class MissionProgress:
    """Latest mission progress: ``current`` item (MISSION_CURRENT), ``reached`` (MISSION_ITEM_REACHED)."""

    current: Optional[int]
    reached: Optional[int]
    total: Optional[int] = None


def wait_item_reached(link: Link, seq: int, *, timeout_s: float,
                      progress: Optional[ProgressCallback] = None) -> MissionProgress:
    """Wait until item ``seq`` is reached (MISSION_ITEM_REACHED >= seq, or MISSION_CURRENT > seq).

    Raises :class:`Timeout` after ``timeout_s`` seconds.
    """
    current: Optional[int] = None
    reached: Optional[int] = None
    total: Optional[int] = None
    t0 = time.monotonic()
    deadline = t0 + timeout_s
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise Timeout(f"item {seq} not reached within {timeout_s:g} s "
                          f"(current item {current}, last reached {reached})")
        msg = link.recv_match(("MISSION_CURRENT", "MISSION_ITEM_REACHED"), min(remaining, 0.5))
        if msg is None:
            if link.silence_s() > max(5.0, min(timeout_s, 10.0)):
                raise LinkLost(f"lost link: nothing heard from the vehicle for {link.silence_s():.1f} s "
                               f"while waiting for item {seq}")
            continue
        if msg.get_type() == "MISSION_CURRENT":
            current = int(msg.seq)
            total = int(getattr(msg, "total", 0) or 0) or total
        else:
            reached = int(msg.seq)
        if progress is not None and current is not None:
            progress(min(current, seq), seq, f"flying item {current}")
        if (reached is not None and reached >= seq) or (current is not None and current > seq):
            return MissionProgress(current=current, reached=reached, total=total)


__all__ = [
    "UploadResult", "MissionProgress", "upload", "download", "clear", "set_current", "start_mission",
    "wait_item_reached", "compare_missions", "compare_items", "mission_result_name", "MAV_RESULT_ACCEPTED",
]
