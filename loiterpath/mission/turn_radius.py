"""Turn radius to plan with: what the airframe can bank to, and what ArduPlane's L1 loop can track.

All speeds in m/s, distances in metres, angles in degrees at the edges. Wind is a velocity vector
(east, north) in m/s, the direction the air moves *towards*.

Two limits apply, and the planned radius is the larger:

* **Bank limit.** A coordinated level turn at bank ``phi`` and ground-relative speed ``V`` has radius
  ``V**2 / (g * tan(phi))``. In wind the aircraft turns at constant *air*speed, so the ground track
  is tightest where the ground speed is highest; the worst case is ``airspeed + |wind|``. We plan at
  ``(1 + margin)`` times that radius so the controller keeps roll authority in reserve.
* **L1 trackability.** ArduPlane guides with an L1 law whose look-ahead distance is
  ``L1 = NAVL1_DAMPING * NAVL1_PERIOD * groundspeed / pi``. The L1 reference point lies on the path
  ahead of the aircraft at distance ``L1``; on a circle of radius ``r`` such a point exists only
  while the chord fits, ``L1 <= 2 r`` (Park, Deyst & How, 2004). Below ``r = L1 / 2`` the loop has no
  reference point on the arc and tracking collapses. This is what the SITL figures show
  (``/work/shared/reference/ardupilot-flight.md``): at 22-23.5 m/s, NAVL1_PERIOD 15, damping 0.75
  (L1 = 79-84 m, so L1/2 = 39-42 m) arcs of 49 m (r/L1 = 0.58-0.62) tracked 2-8 m RMS with the
  ``arcs`` encoding, while 30 m arcs (r/L1 = 0.36-0.38) tracked 29-38 m RMS. So the trackable
  minimum is ``L1_TRACKABLE_FRACTION * L1`` with the fraction 0.5, between the two measured cases
  and on the geometric bound; it is computed with the worst-case ground speed too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

GRAVITY_MSS = 9.80665
#: Radius margin over the pure bank-limited radius (0.2 = plan 20 % wider than the limit).
DEFAULT_BANK_MARGIN = 0.2
#: Trackable radius as a fraction of the L1 distance (see the module docstring).
L1_TRACKABLE_FRACTION = 0.5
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
                          damping: float = DEFAULT_L1_DAMPING,
                          fraction: float = L1_TRACKABLE_FRACTION) -> float:
    """Smallest arc radius (m) ArduPlane's L1 loop tracks well: ``fraction * L1`` (module docstring)."""
    return _finite("fraction", fraction, positive=True) * l1_distance_m(groundspeed_ms, period_s, damping)


@dataclass(frozen=True)
class TurnRadius:
    """A planned turn radius and where it came from (metres, m/s).

    ``radius_m`` = max(``bank_radius_m`` * (1 + margin), ``l1_radius_m``); ``limited_by`` says which
    ("bank" or "l1"). ``groundspeed_max_ms`` is the worst-case ground speed both were computed with.
    """

    radius_m: float
    bank_radius_m: float
    l1_radius_m: float
    groundspeed_max_ms: float
    limited_by: str


def plan_turn_radius(airspeed_ms: float, bank_limit_deg: float, wind_ms=(0.0, 0.0), *,
                     margin: float = DEFAULT_BANK_MARGIN, l1_period_s: float = DEFAULT_L1_PERIOD_S,
                     l1_damping: float = DEFAULT_L1_DAMPING) -> TurnRadius:
    """Turn radius to plan with, from airspeed, bank limit, wind and the L1 tuning.

    >>> round(plan_turn_radius(22.0, 65.0).radius_m, 1)   # ArduPlane SITL: the L1 limit wins
    39.4
    """
    m = _finite("margin", margin, nonneg=True)
    gs = worst_case_groundspeed_ms(airspeed_ms, wind_ms)
    bank = bank_turn_radius_m(gs, bank_limit_deg)
    l1 = l1_trackable_radius_m(gs, l1_period_s, l1_damping)
    with_margin = bank * (1.0 + m)
    if with_margin >= l1:
        return TurnRadius(with_margin, bank, l1, gs, "bank")
    return TurnRadius(l1, bank, l1, gs, "l1")


def turn_radius_m(airspeed_ms: float, bank_limit_deg: float, wind_ms=(0.0, 0.0), **kwargs) -> float:
    """Shorthand for ``plan_turn_radius(...).radius_m`` (metres)."""
    return plan_turn_radius(airspeed_ms, bank_limit_deg, wind_ms, **kwargs).radius_m
