"""``make_tour_plan``: from the aircraft and a list of sensors to a :class:`TourPlan` (geodetic edge).

Positions WGS84 degrees, altitudes m above home (``home[2]`` AMSL), compass headings at this edge;
inside, the local azimuthal-equidistant frame on the sensors' mean position (x east, y north, m).
The turn radius, the loiter model and the arcs' radii come from :func:`.planner.make_plan` for the
first sensor (the same rules as a single-sensor plan); each sensor's flown circle is the flown
radius of its representable commanded radius at its altitude. The order, circulations and legs
come from :func:`loiterpath.tour.plan_tour`. Altitude changes linearly along each leg.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from ..dubins.path import DubinsPath
from ..errors import InputError
from ..geo import compass_to_math
from .items import Mission
from .loiter_model import LoiterModel
from .planner import _circle_time, local_frame, make_plan
from .quantize import representable_loiter_radius
from .sampling import sample_waypoints
from .tour_encode import tour_mission, tour_rows

TOUR_FORMAT = "loiterpath-tour"
TOUR_VERSION = 1


@dataclass(frozen=True)
class Sensor:
    """One sensor as given: ``lat``/``lon`` (deg), ``radius_m`` flown, ``turns``, ``direction``
    ("cw"/"ccw"/"either"), ``alt_m`` above home."""

    lat: float
    lon: float
    radius_m: float
    turns: float = 1.0
    direction: str = "either"
    alt_m: float = 100.0


@dataclass(frozen=True, eq=False)
class TourPlan:
    """A planned tour: ``order`` (indices into ``sensors``), per visit ``directions``, circles
    (flown, commanded radii m), arrival/departure angles (rad, local frame), ``legs`` (DubinsPath,
    local frame), the ``mission``, ``length_m`` (true cost), ``time_s`` (calm air) and notes."""

    origin_lat: float
    origin_lon: float
    start: tuple[float, float, float, float]  # lat, lon, alt m, compass heading deg
    sensors: tuple[Sensor, ...]
    order: tuple[int, ...]
    directions: tuple[str, ...]
    circle_radius_m: tuple[float, ...]
    commanded_radius_m: tuple[float, ...]
    arrival_rad: tuple[float, ...]
    departure_rad: tuple[float, ...]
    legs: tuple[DubinsPath, ...]
    turn_radius_m: float
    airspeed_ms: float
    end: str
    return_to: Optional[tuple[float, float, float]]  # lat, lon, radius m
    encoding: str
    autopilot: str
    mission: Mission
    roles: tuple[str, ...]
    length_m: float
    time_s: float
    method: str
    proven: bool
    home: Optional[tuple[float, float, float]] = None
    notes: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "format": TOUR_FORMAT, "version": TOUR_VERSION,
            "origin": {"lat": self.origin_lat, "lon": self.origin_lon},
            "start": dict(zip(("lat", "lon", "alt_m", "heading_deg"), self.start)),
            "sensors": [s.__dict__ for s in self.sensors],
            "order": list(self.order), "directions": list(self.directions),
            "circle_radius_m": list(self.circle_radius_m), "commanded_radius_m": list(self.commanded_radius_m),
            "arrival_rad": list(self.arrival_rad), "departure_rad": list(self.departure_rad),
            "legs": [p.to_dict() for p in self.legs],
            "turn_radius_m": self.turn_radius_m, "airspeed_ms": self.airspeed_ms, "end": self.end,
            "return_to": list(self.return_to) if self.return_to else None,
            "encoding": self.encoding, "autopilot": self.autopilot, "mission": self.mission.to_dict(),
            "roles": list(self.roles), "length_m": self.length_m, "time_s": self.time_s,
            "method": self.method, "proven": self.proven,
            "home": list(self.home) if self.home else None, "notes": list(self.notes), "extra": self.extra,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    @classmethod
    def from_dict(cls, d: dict) -> "TourPlan":
        if not isinstance(d, dict) or d.get("format") != TOUR_FORMAT:
            raise ValueError('not a loiterpath tour (missing "format": "loiterpath-tour")')
        try:
            st = d["start"]
            return cls(
                origin_lat=float(d["origin"]["lat"]), origin_lon=float(d["origin"]["lon"]),
                start=(float(st["lat"]), float(st["lon"]), float(st["alt_m"]), float(st["heading_deg"])),
                sensors=tuple(Sensor(**s) for s in d["sensors"]), order=tuple(int(v) for v in d["order"]),
                directions=tuple(str(v) for v in d["directions"]),
                circle_radius_m=tuple(map(float, d["circle_radius_m"])),
                commanded_radius_m=tuple(map(float, d["commanded_radius_m"])),
                arrival_rad=tuple(map(float, d["arrival_rad"])), departure_rad=tuple(map(float, d["departure_rad"])),
                legs=tuple(DubinsPath.from_dict(p) for p in d["legs"]), turn_radius_m=float(d["turn_radius_m"]),
                airspeed_ms=float(d["airspeed_ms"]), end=str(d["end"]),
                return_to=tuple(map(float, d["return_to"])) if d.get("return_to") else None,
                encoding=str(d["encoding"]), autopilot=str(d["autopilot"]), mission=Mission.from_dict(d["mission"]),
                roles=tuple(d["roles"]), length_m=float(d["length_m"]), time_s=float(d["time_s"]),
                method=str(d["method"]), proven=bool(d["proven"]),
                home=tuple(map(float, d["home"])) if d.get("home") else None,
                notes=tuple(d.get("notes", ())), extra=dict(d.get("extra") or {}))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"malformed tour: {exc}") from exc

    def local_frame(self):
        return local_frame(self.origin_lat, self.origin_lon)


def make_tour_plan(*, start_lat: float, start_lon: float, start_alt_m: float, heading_deg: float,
                   sensors: Sequence[Sensor], turn_radius_m: Optional[float] = None,
                   airspeed_ms: Optional[float] = None, bank_limit_deg: Optional[float] = None,
                   end: str = "hold", return_to: Optional[Sequence[float]] = None,
                   autopilot: str = "ardupilot", encoding: Optional[str] = None,
                   home: Optional[Sequence[float]] = None, method: str = "auto",
                   time_limit_s: Optional[float] = None, turning: Optional[str] = None) -> TourPlan:
    """Plan a data-collection tour. ``sensors``: :class:`Sensor` list; ``end`` "hold" (circle the
    last sensor) or "return" to ``return_to`` (lat, lon, radius m; default: the start with a
    150 m circle). Speeds, turn radius, autopilot, encoding, home and ``turning`` as
    :func:`.planner.make_plan`. Raises :class:`InputError` naming the bad input."""
    from ..tour import Loiter, ReturnTo, plan_tour

    sensors = list(sensors)
    if not sensors:
        raise InputError("sensors: a tour needs at least one sensor")
    if end not in ("hold", "return"):
        raise InputError(f"end must be hold or return, got {end!r}")
    first = sensors[0]
    base = make_plan(start_lat=start_lat, start_lon=start_lon, start_alt_m=start_alt_m, heading_deg=heading_deg,
                     sensor_lat=first.lat, sensor_lon=first.lon, radius_m=first.radius_m, loiter_alt_m=first.alt_m,
                     turn_radius_m=turn_radius_m, airspeed_ms=airspeed_ms, bank_limit_deg=bank_limit_deg,
                     direction=first.direction, turns=first.turns, autopilot=autopilot, encoding=encoding, home=home,
                     turning=turning)
    model = LoiterModel.from_dict(base.extra["loiter_model"])
    home_amsl = float(base.extra["home_alt_amsl_m"])
    rho = base.turn_radius_m
    lat0 = float(np.mean([s.lat for s in sensors]))
    lon0 = float(np.mean([s.lon for s in sensors]))
    frame = local_frame(lat0, lon0)
    loiters, circles, commanded, navs = [], [], [], []
    for k, s in enumerate(sensors):
        alt_amsl = home_amsl + s.alt_m
        try:
            cmd = representable_loiter_radius(model.commanded_for(s.radius_m, alt_amsl), autopilot, "nearest")
        except InputError as exc:
            raise InputError(f"sensor {k + 1}: radius_m: {exc}") from None
        circle = float(model.flown_radius(cmd, alt_amsl))
        if circle < rho * (1.0 - 1e-9):
            raise InputError(f"sensor {k + 1}: the loiter circle ({circle:.1f} m flown) is tighter than the turn "
                             f"radius ({rho:.1f} m); ask for at least {rho:.0f} m")
        x, y = frame.to_local(s.lat, s.lon)
        loiters.append(Loiter(float(x), float(y), circle, float(s.turns), s.direction, float(s.alt_m), f"sensor {k + 1}"))
        circles.append(circle)
        commanded.append(float(cmd))
        navs.append(float(model.nav_radius(cmd, alt_amsl)))
    x0, y0 = frame.to_local(start_lat, start_lon)
    start = (float(x0), float(y0), float(compass_to_math(heading_deg % 360.0)))
    ret = None
    ret_geo = None
    if end == "return":
        rlat, rlon, rrad = (start_lat, start_lon, 150.0) if return_to is None else (float(v) for v in return_to)
        rx, ry = frame.to_local(rlat, rlon)
        ret = ReturnTo(float(rx), float(ry), float(rrad))
        ret_geo = (rlat, rlon, rrad)
    res = plan_tour(start, loiters, rho, end=ret, method=method, time_limit_s=time_limit_s, turning=turning)
    tas = float(base.extra["true_airspeed_ms"])
    visits = res.visits
    lo_rows = []
    for v in visits:
        lo = loiters[v.index]
        sg = 1.0 if v.direction == "ccw" else -1.0
        lo_rows.append({"x": lo.x_m, "y": lo.y_m, "r": circles[v.index], "nav_r": navs[v.index],
                        "commanded": commanded[v.index], "sigma": sg, "turns": lo.turns, "alt": lo.alt_m,
                        "arrival": v.arrival_rad, "departure": v.departure_rad,
                        "loiter_time_s": lo.turns * _circle_time(circles[v.index], v.direction, tas, (0.0, 0.0))})
    alts = [start_alt_m] + [loiters[v.index].alt_m for v in visits]
    if ret is not None:
        alts.append(alts[-1])

    def alt_at(k):
        a0, a1, ln = alts[k], alts[k + 1], max(res.paths[k].length, 1e-9)
        return lambda s: a0 + (a1 - a0) * np.clip(np.asarray(s, dtype=float), 0.0, ln) / ln

    def sampler(k, path, k_end=None):
        """Waypoints of legs k..k_end (one path when 0-turn visits join them)."""
        end_k = k if k_end is None else k_end
        return sample_waypoints(path, start_alt_m=alts[k], target_alt_m=alts[end_k + 1], max_climb_gradient=1.0)

    hold = None
    if ret is not None:
        ret_cmd = representable_loiter_radius(model.commanded_for(ret.radius_m, home_amsl + alts[-1]), autopilot, "nearest")
        hold = {"x": ret.x_m, "y": ret.y_m, "commanded": float(ret_cmd), "alt": alts[-1]}
    rows = tour_rows(res.paths, lo_rows, encoding=base.encoding, autopilot=autopilot, alt_at=alt_at,
                     arc_commanded_radius_m=base.extra["arc_commanded_radius_m"],
                     arc_nav_radius_m=base.extra["arc_nav_radius_m"],
                     groundspeed_ms=tas, sampler=sampler, end_hold=hold)
    home_t = tuple(home) if home is not None else (start_lat, start_lon, 0.0)
    mission, roles = tour_mission(rows, frame, autopilot=autopilot, home=home_t)
    notes = [n for n in base.notes if not n.startswith("loiter:")]
    if res.refined_gain_m > 0.5:
        notes.append(f"order: re-optimised on the legs as flown, {res.refined_gain_m:,.0f} m shorter than the "
                     f"model's optimum order flown")
    return TourPlan(
        origin_lat=lat0, origin_lon=lon0, start=(start_lat, start_lon, float(start_alt_m), float(heading_deg) % 360.0),
        sensors=tuple(sensors), order=res.order, directions=res.directions,
        circle_radius_m=tuple(circles[v.index] for v in visits),
        commanded_radius_m=tuple(commanded[v.index] for v in visits),
        arrival_rad=tuple(v.arrival_rad for v in visits), departure_rad=tuple(v.departure_rad for v in visits),
        legs=res.paths, turn_radius_m=rho, airspeed_ms=tas, end=end, return_to=ret_geo, encoding=base.encoding,
        autopilot=autopilot, mission=mission, roles=roles, length_m=res.length_m, time_s=res.length_m / tas,
        method=res.method, proven=res.proven, home=tuple(home) if home is not None else None, notes=tuple(notes),
        extra={"lower_bound_m": res.lower_bound_m, "plan_time_s": res.plan_time_s,
               "model_length_m": res.model_length_m, "refined_gain_m": res.refined_gain_m,
               "arc_commanded_radius_m": base.extra["arc_commanded_radius_m"],
               "arc_nav_radius_m": base.extra["arc_nav_radius_m"], "nav_radius_m": navs,
               "loiter_model": base.extra["loiter_model"], "start_local": list(start)})

