"""What the autopilot stores of a loiter item, and the commanded values it can represent.

ArduPilot (libraries/AP_Mission/AP_Mission.cpp, mavlink_int_to_mission_cmd, MAV_CMD_NAV_LOITER_TURNS):
the item is packed into 16 bits. The low byte is the number of turns, ``MIN(255, param1)`` converted
to an integer (truncated); the high byte the radius ``|param3|``: up to 255 m as a whole number of
metres (truncated), above 255 m divided by 10 (truncated, at most 255) with a flag that multiplies
it back by 10 on retrieval. So 80.9 -> 80 m, 256 -> 250 m, 1234 -> 1230 m, 3000 -> 2550 m. The sign
of param3 becomes the direction (negative = counter-clockwise); param2 is not stored. A radius of
0 or 1 m means "use WP_LOITER_RAD", so the smallest radius a plan can command is 2 m.

PX4 keeps ``NAV_LOITER_TIME``/``LOITER_UNLIM`` radii as float32 and time as float seconds.

A planner should *command* a representable radius (:func:`representable_loiter_radius`) and plan
with the circle that this radius is really flown at; :func:`quantize_loiter_radius` gives what the
autopilot makes of any value sent.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from ..errors import InputError
from .items import AUTOPILOTS

#: Smallest |radius| ArduPilot takes as a radius (<= 1 m means WP_LOITER_RAD).
ARDUPILOT_MIN_LOITER_RADIUS_M = 2.0
#: Largest radius a LOITER_TURNS item can store (255 * 10 m).
ARDUPILOT_MAX_LOITER_RADIUS_M = 2550.0
#: Whole metres up to this radius, 10 m steps above it.
ARDUPILOT_FINE_LIMIT_M = 255.0
ARDUPILOT_MAX_TURNS = 255


def _autopilot(autopilot: str) -> str:
    if autopilot not in AUTOPILOTS:
        raise InputError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, got {autopilot!r}")
    return autopilot


def _radius(value) -> float:
    try:
        r = float(value)
    except (TypeError, ValueError):
        raise InputError(f"loiter radius must be a number, got {value!r}") from None
    if not math.isfinite(r) or abs(r) > 3.0e38:  # param3 travels as float32
        raise InputError(f"loiter radius must be finite (and fit a float32), got {value!r}")
    return abs(r)


def float32(value: float) -> float:
    """``value`` rounded to IEEE single precision, as MAVLink carries params and float coordinates."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def ardupilot_loiter_radius(abs_radius_m: float) -> float:
    """|radius| (m) ArduPilot's LOITER_TURNS keeps of a finite ``|param3|`` >= 0 (module docstring):
    whole metres (truncated) up to 255 m, 10 m steps (truncated) above, at most 2550 m."""
    if abs_radius_m <= ARDUPILOT_FINE_LIMIT_M:
        return float(int(abs_radius_m))
    return float(min(255, int(abs_radius_m * 0.1)) * 10)


def quantize_loiter_radius(radius_m: float, autopilot: str = "ardupilot") -> float:
    """|radius| (m) the autopilot stores and flies for a LOITER_TURNS param3 of ``radius_m``.

    ArduPilot: truncated to whole metres up to 255 m, to 10 m steps above (max 2550 m); values of
    0-1 m come back as stored (the autopilot then uses WP_LOITER_RAD). PX4: float32.
    """
    ap = _autopilot(autopilot)
    r = float(np.float32(_radius(radius_m)))  # MAVLink carries param3 as float32
    if ap == "px4":
        return r
    return ardupilot_loiter_radius(r)


def is_representable_loiter_radius(radius_m: float, autopilot: str = "ardupilot") -> bool:
    """True when ``radius_m`` (m, > 1) survives storage unchanged and is not the WP_LOITER_RAD flag."""
    r = _radius(radius_m)
    if _autopilot(autopilot) == "px4":
        return r > 0.0
    return r >= ARDUPILOT_MIN_LOITER_RADIUS_M and quantize_loiter_radius(r, autopilot) == r


def representable_loiter_radius(radius_m: float, autopilot: str = "ardupilot",
                                rounding: str = "nearest") -> float:
    """The representable commanded |radius| (m) nearest ``radius_m`` (or next ``"up"``/``"down"``).

    Raises :class:`InputError` when no representable radius qualifies (ArduPilot: below 2 m or
    above 2550 m).
    """
    ap = _autopilot(autopilot)
    r = _radius(radius_m)
    if rounding not in ("nearest", "up", "down"):
        raise InputError(f"rounding must be 'nearest', 'up' or 'down', got {rounding!r}")
    if ap == "px4":
        if r <= 0.0:
            raise InputError("loiter radius must be > 0")
        return float(np.float32(r))
    lo, hi = ARDUPILOT_MIN_LOITER_RADIUS_M, ARDUPILOT_MAX_LOITER_RADIUS_M
    if r > hi + (5.0 if rounding == "nearest" else 0.0) or (rounding == "down" and r < lo):
        raise InputError(
            f"a loiter radius of {r:.1f} m cannot be commanded on ArduPilot "
            f"(LOITER_TURNS stores {lo:g}-{hi:g} m)")
    if r < lo - (0.5 if rounding == "nearest" else 0.0) and rounding != "up":
        raise InputError(
            f"a loiter radius of {r:.2f} m cannot be commanded on ArduPilot (at least {lo:g} m; "
            "0-1 m means WP_LOITER_RAD)")
    step_fn = {"nearest": np.round, "up": np.ceil, "down": np.floor}[rounding]
    if r <= ARDUPILOT_FINE_LIMIT_M:
        cand = float(step_fn(r))
        if cand > ARDUPILOT_FINE_LIMIT_M:  # ceil/round of 255.x
            cand = 260.0 if rounding == "up" else 255.0
    elif r < 260.0:  # between the whole-metre and the 10 m ranges
        cand = {"up": 260.0, "down": 255.0}.get(rounding, 255.0 if r - 255.0 <= 260.0 - r else 260.0)
    else:
        cand = float(step_fn(r / 10.0) * 10.0)
    return float(min(max(cand, lo), hi))


def check_loiter_radius(radius_m: float, autopilot: str = "ardupilot", name: str = "loiter radius") -> float:
    """Raise :class:`InputError` (naming ``name``) unless ``radius_m`` is exactly representable."""
    if not is_representable_loiter_radius(radius_m, autopilot):
        raise InputError(f"{name}: {float(radius_m):g} m is not a radius {autopilot} can store "
                         f"(it would fly {quantize_loiter_radius(radius_m, autopilot):g} m)")
    return abs(float(radius_m))


def quantize_loiter_turns(turns: float, autopilot: str = "ardupilot") -> float:
    """Turns the autopilot keeps of a LOITER_TURNS param1 (ArduPilot: uint8, truncated, 0-255)."""
    ap = _autopilot(autopilot)
    try:
        t = float(turns)
    except (TypeError, ValueError):
        raise InputError(f"turns must be a number, got {turns!r}") from None
    if not math.isfinite(t) or t < 0.0:
        raise InputError(f"turns must be a finite number >= 0, got {turns!r}")
    if ap == "px4":
        return float(np.float32(t))
    return float(int(min(float(ARDUPILOT_MAX_TURNS), t)))


def quantize_acceptance_radius(radius_m: float, autopilot: str = "ardupilot") -> float:
    """NAV_WAYPOINT param2 as stored: ArduPlane keeps a whole number of metres, 0-255 (0 = auto)."""
    ap = _autopilot(autopilot)
    r = _radius(radius_m)
    if ap == "px4":
        return float(np.float32(r))
    return float(int(min(255.0, r)))
