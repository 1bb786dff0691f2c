"""Turn radius to plan with: what the airframe can bank to, and what ArduPlane's L1 loop can track.

All speeds in m/s, distances in metres, angles in degrees at the edges. Wind is a velocity vector
(east, north) in m/s, the direction the air moves *towards*.

Two limits apply, and the planned radius is the larger:

* **Bank limit.** A coordinated level turn at bank ``phi`` and ground-relative speed ``V`` has radius
  ``V**2 / (g * tan(phi))``. In wind the aircraft turns at constant *air*speed, so the ground track
  is tightest where the ground speed is highest; the worst case is ``airspeed + |wind|``. We plan at
  ``(1 + margin)`` times that radius so the controller keeps roll authority in reserve.
* **L1 trackability.** ArduPlane guides with an L1 law whose look-ahead distance is
  ``L1 = NAVL1_DAMPING * NAVL1_PERIOD * groundspeed / pi``. Its loiter controller
  (AP_L1_Control::update_loiter) has two laws: outside the circle a *capture* law whose lateral
  acceleration is at most ``4 zeta^2 V^2 / L1`` (the same bound holds for its waypoint law), and a
  *circle* law (radial PD plus ``V^2 / R``) used only when it demands no more than the capture law.
  Only the circle law counts as "on the circle" (``reached_loiter_target``), which LOITER_TURNS
  needs before it counts turns or tests its exit. The aircraft settles at ``R`` outside the nav
  circle by ``K / R`` (:mod:`.loiter_model`, ``K = 1050 (T/15)^2`` m^2), where the circle law
  demands ``(V^2 + Kx K) / R`` with ``Kx = (2 pi / T)^2``; so it stays on the circle only while
  ``R >= L1 / (4 zeta^2) * (1 + Kx K / V^2)``, and ``Kx K`` = 184 m^2/s^2 whatever the period.
  At 22-23.5 m/s, period 15, damping 0.75 that is 48-50 m, and the SITL figures
  (``/work/shared/reference/ardupilot-flight.md``) sit on it: 49 m arcs tracked 2-8 m RMS with the
  ``arcs`` encoding, 30 m arcs (commanded ~17 m) 29-38 m RMS; the embedded simulator settles any
  smaller loiter at about 51 m. The trackable minimum is that radius plus ``TRACKABLE_MARGIN``,
  computed at the worst-case ground speed (about 0.63 L1).
* **Roll reserve** (only when the autopilot's roll limit is given, as ``fly`` does). On the flown
  circle the circle law demands ``(V^2 + Kx K) / R`` of lateral acceleration, and entering an arc
  from straight flight it needs more for a few seconds while it rolls in. Where that meets the roll
  limit the arc is flown wide: on ArduPlane SITL in 8 m/s (roll limit 65 deg) a 136 deg first arc
  planned at 61.9 m, the L1 minimum at 30.5 m/s downwind, was flown at the limit for 3 s and left
  34 m outside. In calm air the L1 minimum leaves 60 % of the roll limit's acceleration in reserve
  (22 m/s, 50.8 m), in 5 m/s about 28 % (every flight met its targets), in 8 m/s 17 %. So the radius
  keeps ``ROLL_RESERVE`` (30 %): ``R >= 1.3 (V^2 + Kx K) / (g tan(roll limit))`` at the worst-case
  ground speed. It never binds in calm air at a 65 deg limit; in 8 m/s it gives about 73 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..errors import InputError

GRAVITY_MSS = 9.80665
#: Radius margin over the pure bank-limited radius (0.2 = plan 20 % wider than the limit).
DEFAULT_BANK_MARGIN = 0.2
#: Margin over the smallest radius ArduPlane's loiter law holds (module docstring).
TRACKABLE_MARGIN = 0.05
#: ``Kx * K``: the L1 radial gain times the loiter offset area (m^2/s^2, period-independent).
LOITER_OFFSET_ACCEL = (2.0 * math.pi / 15.0) ** 2 * 1050.0
#: Lateral acceleration kept in reserve below the autopilot's roll limit (module docstring).
ROLL_RESERVE = 0.3
#: ArduPlane SITL plane model values (Tools/autotest/models/plane.parm).
DEFAULT_L1_PERIOD_S = 15.0
DEFAULT_L1_DAMPING = 0.75


def _finite(name: str, value, *, positive: bool = False, nonneg: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    if positive and v <= 0.0:
        raise InputError(f"{name} must be > 0, got {v:g}")
    if nonneg and v < 0.0:
        raise InputError(f"{name} must be >= 0, got {v:g}")
    return v


def wind_vector(wind_ms) -> tuple[float, float]:
    """Validate a wind velocity (east, north) in m/s; returns it as a float pair."""
    if isinstance(wind_ms, tuple) and len(wind_ms) == 2 and all(type(v) in (int, float) for v in wind_ms):
        if all(math.isfinite(v) for v in wind_ms):
            return (float(wind_ms[0]), float(wind_ms[1]))
    try:
        w = np.asarray(wind_ms, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"wind_ms must be two numbers (east, north) in m/s, got {wind_ms!r}") from None
    if w.shape != (2,) or not np.all(np.isfinite(w)):
        raise InputError(f"wind_ms must be two finite numbers (east, north) in m/s, got {wind_ms!r}")
    return (float(w[0]), float(w[1]))


def wind_from(direction_from_deg: float, speed_ms: float) -> tuple[float, float]:
    """Wind velocity (east, north) m/s for a wind blowing FROM the compass direction given (deg)."""
    d = _finite("wind direction", direction_from_deg)
    s = _finite("wind speed", speed_ms, nonneg=True)
    to = math.radians(d + 180.0)
    return (s * math.sin(to), s * math.cos(to))


def worst_case_groundspeed_ms(airspeed_ms: float, wind_ms=(0.0, 0.0)) -> float:
    """Highest ground speed over all headings at ``airspeed_ms`` in ``wind_ms``: airspeed + |wind|."""
    v = _finite("airspeed_ms", airspeed_ms, positive=True)
    wx, wy = wind_vector(wind_ms)
    w = math.hypot(wx, wy)
    if w >= v:
        raise InputError(f"wind speed {w:g} m/s must be below the airspeed {v:g} m/s")
    return v + w


def bank_turn_radius_m(speed_ms: float, bank_deg: float) -> float:
    """Radius (m) of a coordinated level turn at ``speed_ms`` and bank ``bank_deg``: V^2/(g tan phi)."""
    v = _finite("speed", speed_ms, positive=True)
    b = _finite("bank_limit_deg", bank_deg)
    if not 0.0 < b < 90.0:
        raise InputError(f"bank_limit_deg must be between 0 and 90 degrees, got {b:g}")
    return v * v / (GRAVITY_MSS * math.tan(math.radians(b)))


def l1_distance_m(groundspeed_ms: float, period_s: float = DEFAULT_L1_PERIOD_S,
                  damping: float = DEFAULT_L1_DAMPING) -> float:
    """ArduPlane's L1 look-ahead (m): NAVL1_DAMPING * NAVL1_PERIOD * groundspeed / pi."""
    v = _finite("groundspeed", groundspeed_ms, positive=True)
    p = _finite("l1_period_s", period_s, positive=True)
    d = _finite("l1_damping", damping, positive=True)
    return d * p * v / math.pi


def l1_trackable_radius_m(groundspeed_ms: float, period_s: float = DEFAULT_L1_PERIOD_S,
                          damping: float = DEFAULT_L1_DAMPING, margin: float = TRACKABLE_MARGIN) -> float:
    """Smallest turn radius (m) ArduPlane's L1 loop holds as a circle at ``groundspeed_ms``:
    ``(1 + margin) * L1 / (4 zeta^2) * (1 + Kx K / V^2)`` (module docstring)."""
    v = _finite("groundspeed", groundspeed_ms, positive=True)
    d = _finite("l1_damping", damping, positive=True)
    m = _finite("margin", margin, nonneg=True)
    return (1.0 + m) * l1_distance_m(v, period_s, d) / (4.0 * d * d) * (1.0 + LOITER_OFFSET_ACCEL / (v * v))


@dataclass(frozen=True)
class TurnRadius:
    """A planned turn radius and where it came from (metres, m/s).

    ``radius_m`` = max(``bank_radius_m`` * (1 + margin), ``l1_radius_m``, ``roll_radius_m``);
    ``limited_by`` says which ("bank", "l1" or "roll"). ``groundspeed_max_ms`` is the worst-case
    ground speed they were computed with; ``roll_radius_m`` 0 when no roll limit was given.
    """

    radius_m: float
    bank_radius_m: float
    l1_radius_m: float
    groundspeed_max_ms: float
    limited_by: str
    roll_radius_m: float = 0.0


def roll_reserve_radius_m(groundspeed_ms: float, roll_limit_deg: float, reserve: float = ROLL_RESERVE) -> float:
    """Smallest radius (m) whose circle-law demand ``(V^2 + Kx K) / R`` at ``groundspeed_ms`` stays
    ``reserve`` below the acceleration of the roll limit (module docstring)."""
    v = _finite("groundspeed", groundspeed_ms, positive=True)
    b = _finite("roll_limit_deg", roll_limit_deg)
    if not 0.0 < b < 90.0:
        raise InputError(f"roll_limit_deg must be between 0 and 90 degrees, got {b:g}")
    r = _finite("reserve", reserve, nonneg=True)
    return (1.0 + r) * (v * v + LOITER_OFFSET_ACCEL) / (GRAVITY_MSS * math.tan(math.radians(b)))


def plan_turn_radius(airspeed_ms: float, bank_limit_deg: float, wind_ms=(0.0, 0.0), *,
                     margin: float = DEFAULT_BANK_MARGIN, l1_period_s: float = DEFAULT_L1_PERIOD_S,
                     l1_damping: float = DEFAULT_L1_DAMPING, roll_limit_deg: Optional[float] = None) -> TurnRadius:
    """Turn radius to plan with, from airspeed, bank limit, wind, the L1 tuning and (optional) the
    autopilot's roll limit (deg), which keeps the roll reserve (module docstring).

    >>> round(plan_turn_radius(22.0, 65.0).radius_m, 1)   # ArduPlane SITL: the L1 limit wins
    50.8
    """
    m = _finite("margin", margin, nonneg=True)
    gs = worst_case_groundspeed_ms(airspeed_ms, wind_ms)
    bank = bank_turn_radius_m(gs, bank_limit_deg)
    l1 = l1_trackable_radius_m(gs, l1_period_s, l1_damping)
    roll = roll_reserve_radius_m(gs, roll_limit_deg) if roll_limit_deg is not None else 0.0
    with_margin = bank * (1.0 + m)
    best, which = max((with_margin, "bank"), (l1, "l1"), (roll, "roll"), key=lambda c: c[0])
    return TurnRadius(best, bank, l1, gs, which, roll)


def turn_radius_m(airspeed_ms: float, bank_limit_deg: float, wind_ms=(0.0, 0.0), **kwargs) -> float:
    """Shorthand for ``plan_turn_radius(...).radius_m`` (metres)."""
    return plan_turn_radius(airspeed_ms, bank_limit_deg, wind_ms, **kwargs).radius_m
