"""The Plan: everything a mission was built from and everything a later check needs.

Local frame: azimuthal-equidistant on the sensor (``origin_lat``/``origin_lon``), x east, y north,
metres; the target circle is centred on the origin. Headings in the path are math headings
(radians from east, counter-clockwise); ``start_heading_deg`` is a compass heading.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..dubins.path import DubinsPath
from .items import Mission

PLAN_FORMAT = "loiterpath-plan"
PLAN_VERSION = 1


@dataclass(frozen=True, eq=False)
class Plan:
    """An immutable mission plan. Distances in metres, speeds in m/s, times in seconds.

    - ``path``: the continuous shortest path in the local frame, ending tangent to the circle of
      radius ``circle_radius_m`` (the circle the aircraft is expected to fly) in ``direction``.
    - ``commanded_radius_m``: the |radius| put in the loiter item (quantised as the autopilot stores
      it) so that the flown circle is ``circle_radius_m``.
    - ``waypoints``: (n, 3) array of lat (deg), lon (deg), alt (m above home) of the path's
      NAV_WAYPOINTs / arc ends in flight order, the last one the arrival point on the circle.
    - ``mission``: the items to upload or export.
    """

    origin_lat: float
    origin_lon: float
    start_lat: float
    start_lon: float
    start_alt_m: float
    start_heading_deg: float
    path: DubinsPath
    circle_radius_m: float
    commanded_radius_m: float
    direction: str
    turn_radius_m: float
    airspeed_ms: float
    groundspeed_ms: float
    loiter_alt_m: float
    turns: float
    after: str
    encoding: str
    autopilot: str
    waypoints: np.ndarray
    mission: Mission
    expected_length_m: float
    expected_time_s: float
    home: Optional[tuple[float, float, float]] = None  # lat, lon, alt AMSL (m)
    wind_ms: tuple[float, float] = (0.0, 0.0)  # wind velocity east, north (m/s), blowing towards
    notes: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        wp = np.asarray(self.waypoints, dtype=float).reshape(-1, 3)
        wp.setflags(write=False)
        object.__setattr__(self, "waypoints", wp)
        object.__setattr__(self, "notes", tuple(self.notes))
        if self.direction not in ("cw", "ccw"):
            raise ValueError(f"direction must be 'cw' or 'ccw', got {self.direction!r}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Plan):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    @property
    def loiter_signed_radius_m(self) -> float:
        """The loiter item's param3: positive = clockwise, negative = counter-clockwise."""
        return self.commanded_radius_m if self.direction == "cw" else -self.commanded_radius_m

    @property
    def start_local(self) -> tuple[float, float, float]:
        """Start pose (x, y, theta) in the local frame."""
        return self.path.start

    def to_dict(self) -> dict:
        d = {
            "format": PLAN_FORMAT,
            "version": PLAN_VERSION,
            "origin": {"lat": self.origin_lat, "lon": self.origin_lon},
            "start": {
                "lat": self.start_lat, "lon": self.start_lon,
                "alt_m": self.start_alt_m, "heading_deg": self.start_heading_deg,
            },
            "path": self.path.to_dict(),
            "circle_radius_m": self.circle_radius_m,
            "commanded_radius_m": self.commanded_radius_m,
            "direction": self.direction,
            "turn_radius_m": self.turn_radius_m,
            "airspeed_ms": self.airspeed_ms,
            "groundspeed_ms": self.groundspeed_ms,
            "loiter_alt_m": self.loiter_alt_m,
            "turns": self.turns,
            "after": self.after,
            "encoding": self.encoding,
            "autopilot": self.autopilot,
            "waypoints": self.waypoints.tolist(),
            "mission": self.mission.to_dict(),
            "expected_length_m": self.expected_length_m,
            "expected_time_s": self.expected_time_s,
            "home": list(self.home) if self.home is not None else None,
            "wind_ms": list(self.wind_ms),
            "notes": list(self.notes),
            "extra": self.extra,
        }
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    @classmethod
    def from_dict(cls, d: dict) -> "Plan":
        if not isinstance(d, dict) or d.get("format") != PLAN_FORMAT:
            raise ValueError("not a loiterpath plan (missing \"format\": \"loiterpath-plan\")")
        if d.get("version") != PLAN_VERSION:
            raise ValueError(f"unsupported plan version {d.get('version')!r} (this reads {PLAN_VERSION})")
        try:
            home = d.get("home")
            plan = cls(
                origin_lat=float(d["origin"]["lat"]), origin_lon=float(d["origin"]["lon"]),
                start_lat=float(d["start"]["lat"]), start_lon=float(d["start"]["lon"]),
                start_alt_m=float(d["start"]["alt_m"]), start_heading_deg=float(d["start"]["heading_deg"]),
                path=DubinsPath.from_dict(d["path"]),
                circle_radius_m=float(d["circle_radius_m"]),
                commanded_radius_m=float(d["commanded_radius_m"]),
                direction=str(d["direction"]),
                turn_radius_m=float(d["turn_radius_m"]),
                airspeed_ms=float(d["airspeed_ms"]), groundspeed_ms=float(d["groundspeed_ms"]),
                loiter_alt_m=float(d["loiter_alt_m"]), turns=float(d["turns"]),
                after=str(d["after"]), encoding=str(d["encoding"]), autopilot=str(d["autopilot"]),
                waypoints=np.asarray(d["waypoints"], dtype=float).reshape(-1, 3),
                mission=Mission.from_dict(d["mission"]),
                expected_length_m=float(d["expected_length_m"]),
                expected_time_s=float(d["expected_time_s"]),
                home=tuple(float(v) for v in home) if home is not None else None,
                wind_ms=tuple(float(v) for v in d.get("wind_ms", (0.0, 0.0))),
                notes=tuple(str(n) for n in d.get("notes", ())),
                extra=dict(d.get("extra") or {}),
            )
        except (KeyError, TypeError, IndexError) as exc:
            raise ValueError(f"malformed plan: missing or wrong field ({exc})") from exc
        for name in ("circle_radius_m", "commanded_radius_m", "turn_radius_m", "groundspeed_ms"):
            v = getattr(plan, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"malformed plan: {name} must be > 0, got {v!r}")
        return plan

    @classmethod
    def from_json(cls, text: str) -> "Plan":
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"plan is not valid JSON: {exc}") from exc
        return cls.from_dict(d)
