"""Vehicle control: arm/disarm, flight modes, message rates, parameters.

Modes are given by name (``"AUTO"``, ``"GUIDED"``, ``"LOITER"``, ``"RTL"``, ``"TAKEOFF"``, ...) or
number. ArduPlane uses HEARTBEAT ``custom_mode`` numbers (AUTO 10, RTL 11, LOITER 12, TAKEOFF 13,
GUIDED 15); PX4 packs ``main_mode << 16 | sub_mode << 24`` (AUTO.MISSION = main 4, sub 4). A mode
change is sent as ``MAV_CMD_DO_SET_MODE`` and counts as done only when a HEARTBEAT shows it.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Iterable, Optional

from ..errors import InputError
from .command import MAV_RESULT_ACCEPTED, command_long
from .connection import MAVLINK, Link
from .errors import ArmingRefused, LinkError, ModeChangeFailed, Timeout

log = logging.getLogger(__name__)

MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1

ARDUPLANE_MODES = {
    "MANUAL": 0, "CIRCLE": 1, "STABILIZE": 2, "TRAINING": 3, "ACRO": 4, "FBWA": 5, "FBWB": 6,
    "CRUISE": 7, "AUTOTUNE": 8, "AUTO": 10, "RTL": 11, "LOITER": 12, "TAKEOFF": 13, "GUIDED": 15,
}
# PX4 (main, sub) for the same intents; names also accepted in PX4's own spelling.
PX4_MODES = {
    "MANUAL": (1, 0), "ALTCTL": (2, 0), "POSCTL": (3, 0), "STABILIZE": (7, 0), "ACRO": (5, 0),
    "OFFBOARD": (6, 0), "AUTO": (4, 4), "MISSION": (4, 4), "AUTO.MISSION": (4, 4),
    "LOITER": (4, 3), "AUTO.LOITER": (4, 3), "RTL": (4, 5), "AUTO.RTL": (4, 5),
    "TAKEOFF": (4, 2), "AUTO.TAKEOFF": (4, 2), "LAND": (4, 6), "AUTO.LAND": (4, 6),
}


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's HEARTBEAT.custom_mode for (main_mode, sub_mode)."""
    return (int(main) << 16) | (int(sub) << 24)


def mode_number(link: Link, mode: str | int) -> tuple[int, tuple[float, float]]:
    """(custom_mode as HEARTBEAT shows it, (param2, param3) for MAV_CMD_DO_SET_MODE)."""
    if link.autopilot == "px4":
        if isinstance(mode, int):
            main, sub = (mode >> 16) & 0xFF, (mode >> 24) & 0xFF
        else:
            key = mode.strip().upper()
            if key not in PX4_MODES:
                raise InputError(f"unknown PX4 mode {mode!r} (known: {', '.join(sorted(PX4_MODES))})")
            main, sub = PX4_MODES[key]
        return px4_custom_mode(main, sub), (float(main), float(sub))
    if isinstance(mode, int):
        return mode, (float(mode), 0.0)
    key = mode.strip().upper()
    if key not in ARDUPLANE_MODES:
        raise InputError(f"unknown ArduPlane mode {mode!r} (known: {', '.join(ARDUPLANE_MODES)})")
    n = ARDUPLANE_MODES[key]
    return n, (float(n), 0.0)


def mode_name(autopilot: str, custom_mode: Optional[int]) -> str:
    """Readable name of a HEARTBEAT custom_mode (``"AUTO"``, ``"AUTO.MISSION"``, or the number)."""
    if custom_mode is None:
        return "?"
    if autopilot == "px4":
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        matches = [n for n, ms in PX4_MODES.items() if ms == (main, sub)]
        dotted = [n for n in matches if "." in n]
        return (dotted or matches or [f"PX4 {main}.{sub}"])[0]
    for name, n in ARDUPLANE_MODES.items():
        if n == custom_mode:
            return name
    return f"mode {custom_mode}"


def _wait_heartbeat(link: Link, pred, timeout_s: float):
    return link.recv_match("HEARTBEAT", timeout_s,
                           condition=lambda m: m.get_srcComponent() == link.target_component and pred(m))


@dataclass(frozen=True)
class ModeChange:
    """Monotonic-clock times (s) of a mode change: sent, COMMAND_ACK received, HEARTBEAT showed it.

    ``already`` is True when the vehicle was in the mode before (nothing was sent).
    """

    mode: int
    sent_s: float
    acked_s: float
    confirmed_s: float
    already: bool = False


def set_mode(link: Link, mode: str | int, *, timeout_s: float = 3.0, retries: int = 2) -> ModeChange:
    """Switch flight mode and wait until a HEARTBEAT shows it.

    Raises :class:`CommandRejected` when refused, :class:`ModeChangeFailed` when the HEARTBEAT never
    shows the mode.
    """
    number, (p2, p3) = mode_number(link, mode)
    t0 = time.monotonic()
    if link.custom_mode == number:
        return ModeChange(number, t0, t0, t0, already=True)
    command_long(link, MAV_CMD_DO_SET_MODE, (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, p2, p3),
                 timeout_s=min(timeout_s, 1.5), retries=retries, what=f"set mode {mode}")
    t_ack = time.monotonic()
    hb = _wait_heartbeat(link, lambda m: int(m.custom_mode) == number, timeout_s)
    if hb is None:
        raise ModeChangeFailed(
            f"mode change to {mode} was accepted but the vehicle still reports "
            f"{mode_name(link.autopilot, link.custom_mode)} after {timeout_s:g} s")
    return ModeChange(number, t0, t_ack, time.monotonic())


def arm(link: Link, *, force: bool = False, timeout_s: float = 3.0, retries: int = 1) -> None:
    """Arm (MAV_CMD_COMPONENT_ARM_DISARM param1=1). Refusal -> :class:`ArmingRefused` with reasons."""
    _arm_disarm(link, True, force, timeout_s, retries)


def disarm(link: Link, *, force: bool = False, timeout_s: float = 3.0, retries: int = 1) -> None:
    """Disarm. A flying vehicle usually refuses (-> :class:`ArmingRefused`) unless ``force``."""
    _arm_disarm(link, False, force, timeout_s, retries)


def _arm_disarm(link: Link, on: bool, force: bool, timeout_s: float, retries: int) -> None:
    what = "arm" if on else "disarm"
    command_long(link, MAV_CMD_COMPONENT_ARM_DISARM, (1.0 if on else 0.0, 21196.0 if force else 0.0),
                 timeout_s=min(timeout_s, 1.5), retries=retries, error_class=ArmingRefused, what=what)
    hb = _wait_heartbeat(link, lambda m: bool(m.base_mode & MAVLINK.MAV_MODE_FLAG_SAFETY_ARMED) == on,
                         timeout_s)
    if hb is None:
        raise Timeout(f"{what} was accepted but the HEARTBEAT does not show it after {timeout_s:g} s")


def request_message_interval(link: Link, message: int | str, hz: float, *, timeout_s: float = 1.5,
                             retries: int = 2) -> None:
    """Ask for ``message`` (id or name) at ``hz`` (0 = stop, <0 = default rate) on this link."""
    if isinstance(message, str):
        msg_id = getattr(MAVLINK, f"MAVLINK_MSG_ID_{message.upper()}", None)
        if msg_id is None:
            raise InputError(f"unknown MAVLink message {message!r}")
    else:
        msg_id = int(message)
    if not math.isfinite(hz):
        raise InputError("message rate must be finite")
    interval_us = -1.0 if hz == 0 else (0.0 if hz < 0 else 1e6 / hz)
    command_long(link, MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, interval_us, 0.0),
                 timeout_s=timeout_s, retries=retries, what=f"set message interval of {message}")


def request_telemetry(link: Link, hz: float = 10.0) -> list[str]:
    """Ask for the messages the telemetry reader uses at ``hz``; returns those the vehicle refused."""
    refused = []
    for name, rate in (("GLOBAL_POSITION_INT", hz), ("VFR_HUD", hz), ("MISSION_CURRENT", min(hz, 2.0)),
                       ("NAV_CONTROLLER_OUTPUT", min(hz, 5.0))):
        try:
            request_message_interval(link, name, rate)
        except LinkError as exc:  # refused or unanswered: the default stream stays
            refused.append(f"{name}: {exc}")
    return refused


# ----------------------------------------------------------------------------- parameters
def set_param(link: Link, name: str, value: float, *, timeout_s: float = 0.5, retries: int = 3) -> float:
    """Set a parameter (PARAM_SET) and return the value the vehicle echoes in PARAM_VALUE (as it
    stores it: an integer parameter is truncated). :class:`Timeout` when it never answers."""
    if not name or len(name) > 16:
        raise InputError(f"parameter name {name!r} must be 1..16 characters")
    if not math.isfinite(value):
        raise InputError(f"parameter {name}: value must be finite, got {value!r}")
    for _ in range(retries + 1):
        link.send(link.mav.param_set_encode(link.target_system, link.target_component, name.encode("ascii"),
                                            float(value), MAVLINK.MAV_PARAM_TYPE_REAL32))
        msg = link.recv_match("PARAM_VALUE", timeout_s, condition=lambda m: _param_id(m) == name)
        if msg is not None:
            return float(msg.param_value)
    raise Timeout(f"no PARAM_VALUE for {name} after {retries + 1} PARAM_SET")


def _param_id(msg) -> str:
    pid = msg.param_id if isinstance(msg.param_id, str) else bytes(msg.param_id).decode("ascii", "replace")
    return pid.rstrip("\x00")


def read_params(link: Link, names: Iterable[str], *, timeout_s: float = 0.5,
                retries: int = 3) -> dict[str, float]:
    """Read parameters with PARAM_REQUEST_READ; returns those the vehicle answered (others absent).

    All requests go out together and unanswered ones are re-sent up to ``retries`` times, so a
    parameter the firmware does not have costs ``timeout_s * (retries + 1)`` once, not per name.
    """
    wanted = [n for n in dict.fromkeys(names)]
    for n in wanted:
        if not n or len(n) > 16:
            raise InputError(f"parameter name {n!r} must be 1..16 characters")
    got: dict[str, float] = {}
    for attempt in range(retries + 1):
        missing = [n for n in wanted if n not in got]
        if not missing:
            break
        for n in missing:
            link.send(link.mav.param_request_read_encode(link.target_system, link.target_component,
                                                         n.encode("ascii"), -1))
        deadline = time.monotonic() + timeout_s
        while any(n not in got for n in missing):
            msg = link.recv_match("PARAM_VALUE", max(deadline - time.monotonic(), 0.0))
            if msg is None:
                break
            pid = _param_id(msg)
            if pid in wanted:
                got[pid] = float(msg.param_value)
    return got


@dataclass(frozen=True)
class FlightParams:
    """The vehicle's flight parameters that shape a plan (None = not read).

    ``roll_limit_deg`` (deg), ``airspeed_cruise_ms`` (m/s), ``loiter_radius_m`` (m, signed as
    stored: negative = counter-clockwise), ``l1_period_s`` (s), ``l1_damping``; ``sources`` names
    the parameter each came from.
    """

    roll_limit_deg: Optional[float]
    airspeed_cruise_ms: Optional[float]
    loiter_radius_m: Optional[float]
    l1_period_s: Optional[float]
    l1_damping: Optional[float]
    sources: tuple[tuple[str, str], ...] = ()


# (field, [(param name, scale to SI)] in preference order)
_FLIGHT_PARAMS = {
    "ardupilot": (
        ("roll_limit_deg", (("ROLL_LIMIT_DEG", 1.0), ("LIM_ROLL_CD", 0.01))),
        ("airspeed_cruise_ms", (("AIRSPEED_CRUISE", 1.0), ("TRIM_ARSPD_CM", 0.01))),
        ("loiter_radius_m", (("WP_LOITER_RAD", 1.0),)),
        ("l1_period_s", (("NAVL1_PERIOD", 1.0),)),
        ("l1_damping", (("NAVL1_DAMPING", 1.0),)),
    ),
    "px4": (
        ("roll_limit_deg", (("FW_R_LIM", 1.0),)),
        ("airspeed_cruise_ms", (("FW_AIRSPD_TRIM", 1.0),)),
        ("loiter_radius_m", (("NAV_LOITER_RAD", 1.0),)),
        ("l1_period_s", (("FW_L1_PERIOD", 1.0),)),
        ("l1_damping", (("FW_L1_DAMPING", 1.0),)),
    ),
}


def read_flight_params(link: Link, *, timeout_s: float = 0.5, retries: int = 3) -> FlightParams:
    """Read roll limit, cruise airspeed, loiter radius and L1 tuning (new names, then legacy ones)."""
    table = _FLIGHT_PARAMS["px4" if link.autopilot == "px4" else "ardupilot"]
    values = read_params(link, [name for _, opts in table for name, _ in opts[:1]],
                         timeout_s=timeout_s, retries=retries)
    legacy = [name for field_, opts in table for name, _ in opts[1:] if opts[0][0] not in values]
    if legacy:
        values.update(read_params(link, legacy, timeout_s=timeout_s, retries=retries))
    out: dict[str, Optional[float]] = {}
    sources = []
    for field_, opts in table:
        out[field_] = None
        for name, scale in opts:
            if name in values:
                out[field_] = values[name] * scale
                sources.append((field_, name))
                break
    return FlightParams(**out, sources=tuple(sources))


__all__ = [
    "set_param",
    "ARDUPLANE_MODES", "PX4_MODES", "FlightParams", "ModeChange", "arm", "disarm", "set_mode", "mode_name",
    "mode_number", "px4_custom_mode", "request_message_interval", "request_telemetry", "read_params",
    "read_flight_params", "MAV_RESULT_ACCEPTED",
]
