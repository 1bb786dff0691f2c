"""Pass/fail thresholds that scale with the plan, and the verdict per criterion.

Default rules (rho = the plan's turn radius, R = the loiter circle radius it expects to fly,
V = planned ground speed, T = the plan's expected time to the circle); every one can be overridden:

==========================  =========================================================  ==========
criterion                   passes when                                                default
==========================  =========================================================  ==========
transit_rms                 RMS cross-track error before capture <=                    max(10 m, 0.2 rho)
transit_max                 largest cross-track error before capture <=                max(25 m, 0.5 rho)
loiter_reached              the track captures the circle: | r - R | <= band,           band = max(2 m, 0.08 R)
                            course within 20 deg of the tangent in the planned
                            direction, held for 5 s
capture_time                capture time after the mission start <=                     2 T + pi rho / V
direction                   circulation (sign of the angular rate about the centre)    the plan's
                            is the planned one
loiter_radius               | mean flown radius - R | <=                                max(2 m, 0.08 R)
loiter_spread               standard deviation of the flown radius <=                   max(3 m, 0.05 R)
loiter_turns                turns flown after capture >=                                min(1, plan turns)
                                                                                        (1 if turns is 0)
altitude                    RMS altitude error while loitering <=                       10 m
data_gaps                   longest interval without samples <=                         max(3 s, 2 rho / V)
==========================  =========================================================  ==========

The band, heading tolerance and hold time define capture (ArduPilot-flight measurements: "on the
flown circle within 8 %, heading within 20 deg of tangent, held 5 s").
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import TYPE_CHECKING, Optional

from ..errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from ..mission.plan import Plan
    from .metrics import Metrics

PASS = "pass"
FAIL = "fail"
NOT_MEASURED = "not measured"


@dataclass(frozen=True)
class Thresholds:
    """Limits of the check. ``None`` = derive the default from the plan (see the module docstring).

    Distances in metres, times in seconds, angles in degrees. :meth:`resolve` fills every field.
    """

    transit_rms_m: Optional[float] = None
    transit_max_m: Optional[float] = None
    capture_band_m: Optional[float] = None
    capture_heading_deg: Optional[float] = None
    capture_hold_s: Optional[float] = None
    capture_time_max_s: Optional[float] = None
    radius_error_max_m: Optional[float] = None
    radius_spread_max_m: Optional[float] = None
    min_turns: Optional[float] = None
    altitude_rms_max_m: Optional[float] = None
    max_gap_s: Optional[float] = None

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise InputError(f"threshold {f.name} must be a number, got {v!r}") from None
            if not (math.isfinite(fv) and fv >= 0.0):
                raise InputError(f"threshold {f.name} must be finite and >= 0, got {v!r}")
            object.__setattr__(self, f.name, fv)

    def resolve(self, plan: "Plan") -> "Thresholds":
        """A copy with every ``None`` replaced by its plan-scaled default."""
        rho = float(plan.turn_radius_m)
        R = float(plan.circle_radius_m)
        V = float(plan.groundspeed_ms)
        T = float(plan.expected_time_s)
        turns = float(plan.turns)
        defaults = {
            "transit_rms_m": max(10.0, 0.2 * rho),
            "transit_max_m": max(25.0, 0.5 * rho),
            "capture_band_m": max(2.0, 0.08 * R),
            "capture_heading_deg": 20.0,
            "capture_hold_s": 5.0,
            "capture_time_max_s": 2.0 * T + math.pi * rho / V,
            "radius_error_max_m": max(2.0, 0.08 * R),
            "radius_spread_max_m": max(3.0, 0.05 * R),
            "min_turns": min(1.0, turns) if turns > 0 else 1.0,
            "altitude_rms_max_m": 10.0,
            "max_gap_s": max(3.0, 2.0 * rho / V),
        }
        return replace(self, **{k: v for k, v in defaults.items() if getattr(self, k) is None})

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Verdict:
    """The outcome of one criterion: ``status`` is "pass", "fail" or "not measured".

    ``value`` is what was measured and ``limit`` the threshold, both in ``unit``; ``rule`` says how
    they are compared; ``detail`` explains a failure or why it was not measured.
    """

    name: str
    status: str
    value: Optional[float | str]
    limit: Optional[float | str]
    unit: str
    rule: str
    detail: str = ""

    @property
    def passed(self) -> bool:
        return self.status == PASS

    def to_dict(self) -> dict:
        return asdict(self)


def _cmp(name: str, value: Optional[float], limit: float, unit: str, op: str, what: str,
         missing: str = "") -> Verdict:
    if value is None or not math.isfinite(value):
        return Verdict(name, NOT_MEASURED, None, limit, unit, f"{what} {op} {limit:.3g} {unit}", missing)
    ok = value <= limit if op == "<=" else value >= limit
    detail = "" if ok else f"{what} {value:.3g} {unit} is {'above' if op == '<=' else 'below'} {limit:.3g} {unit}"
    return Verdict(name, PASS if ok else FAIL, float(value), float(limit), unit, f"{what} {op} {limit:.3g} {unit}",
                   detail)


def judge(metrics: "Metrics", limits: Thresholds, planned_direction: str) -> tuple[Verdict, ...]:
    """One :class:`Verdict` per criterion from :class:`~loiterpath.check.metrics.Metrics` and resolved limits.

    A criterion whose data is absent is "not measured"; the overall check fails only on "fail", and
    a track that never captures fails ``loiter_reached`` (so its loiter criteria cannot pass it).
    """
    tr, lo, dq = metrics.transit, metrics.loiter, metrics.quality
    no_transit = "no samples before capture"
    no_loiter = "the track never captured the circle" if not lo.captured else "no samples after capture"
    out = [
        _cmp("transit_rms", tr.xtrack_rms_m if tr.n_points else None, limits.transit_rms_m, "m", "<=",
             "transit cross-track RMS", no_transit),
        _cmp("transit_max", tr.xtrack_max_m if tr.n_points else None, limits.transit_max_m, "m", "<=",
             "transit cross-track max", no_transit),
    ]
    if lo.captured:
        out.append(Verdict("loiter_reached", PASS, "captured", "captured", "", "the track captures the circle"))
    else:
        why = "never within the radius band" if not lo.reached_circle else \
            "reached the circle but never held course on the planned tangent"
        out.append(Verdict("loiter_reached", FAIL, "not captured", "captured", "", "the track captures the circle",
                           f"{why} (band {limits.capture_band_m:g} m, course {limits.capture_heading_deg:g} deg, "
                           f"held {limits.capture_hold_s:g} s)"))
    out.append(_cmp("capture_time", lo.capture_time_s if lo.captured else None, limits.capture_time_max_s, "s",
                    "<=", "capture time", no_loiter))
    if lo.direction is None:
        out.append(Verdict("direction", NOT_MEASURED, None, planned_direction, "", "circulation is the planned one",
                           "the track never circled the centre"))
    else:
        ok = lo.direction == planned_direction
        out.append(Verdict("direction", PASS if ok else FAIL, lo.direction, planned_direction, "",
                           "circulation is the planned one",
                           "" if ok else f"flew {lo.direction}, planned {planned_direction}"))
    meas = lo.captured and lo.n_points >= 2
    out.append(_cmp("loiter_radius", abs(lo.radius_error_m) if meas else None, limits.radius_error_max_m, "m",
                    "<=", "|mean flown radius - planned|", no_loiter))
    out.append(_cmp("loiter_spread", lo.radius_std_m if meas else None, limits.radius_spread_max_m, "m", "<=",
                    "flown radius standard deviation", no_loiter))
    out.append(_cmp("loiter_turns", lo.turns_completed if lo.captured else None, limits.min_turns, "turns", ">=",
                    "turns flown after capture", no_loiter))
    out.append(_cmp("altitude", lo.alt_error_rms_m if meas else None, limits.altitude_rms_max_m, "m", "<=",
                    "loiter altitude RMS error", no_loiter))
    out.append(_cmp("data_gaps", dq.max_gap_s, limits.max_gap_s, "s", "<=", "longest gap between samples",
                    "fewer than two samples"))
    return tuple(out)
