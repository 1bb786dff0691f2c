"""A tour's mission items: per leg the single-sensor encodings (:mod:`.encode`), per loiter a
``NAV_LOITER_TURNS`` (ArduPilot) or ``NAV_LOITER_TIME`` (PX4) left along its tangent.

Local frame x east, y north (m); altitudes m above home. How a loiter is left at the planned
departure (docs/tour.md): its item has param4 = 1 (leave along the tangent) and the next nav item
is an *exit marker* placed as :func:`.encode.arcs_rows` places one after an arc: 200 m ahead on
the departure tangent, turned ``EXIT_LEAD_DEG`` further round, accepted at once. ArduPlane leaves
a LOITER_TURNS once its turns are flown and its heading points within 10 deg of the next item, so
it leaves at the planned tangent (up to 20 deg late if the turns finish after it). PX4 leaves a
NAV_LOITER_TIME after its time, towards the next waypoint along the tangent (as far as it can:
its exit point follows its timer, not our angle). A leg that starts with a straight needs no
marker: the straight's end is the target. The last loiter is followed by LOITER_UNLIM (hold) or,
when returning, by the return leg and a LOITER_UNLIM at the return point.

A 0-turn visit left where it is reached (:func:`touch_and_go`) is no loiter: the legs before and
after it are one path, the circle a point of it. Commanding a loiter there made the autopilot
bank onto the circle and back within a second (the legs' arcs there curve the other way) and come
late to the next arc, which it then flew a whole extra turn of (issue 16: 104 m off a leg).
"""

from __future__ import annotations

import math
from typing import Callable, Optional, Sequence

from ..dubins.path import DubinsPath
from .encode import (
    EXIT_LEAD_DEG, EXIT_MARKER_MARGIN_M, EXIT_TARGET_DISTANCE_M, MIN_LOITER_SWEEP_DEG, ROLE_EXIT, ROLE_HOLD,
    ROLE_TARGET,
    STRAIGHT_END_LEAD_S, _Rows, arcs_rows, home_item, waypoints_rows,
)
from .items import (
    MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT, Mission,
)
from .quantize import quantize_acceptance_radius, quantize_loiter_turns

ROLE_TOUR_EXIT = "loiter-exit"


def _extend(rows: _Rows, other: _Rows) -> None:
    rows.cmd.extend(other.cmd)
    rows.x.extend(other.x)
    rows.y.extend(other.y)
    rows.roles.extend(other.roles)


def exit_marker(rows: _Rows, cx: float, cy: float, r: float, nav_r: float, phi: float, sigma: float,
                alt: float, autopilot: str) -> None:
    """A NAV_WAYPOINT that makes the loiter (centre, flown ``r``, ``nav_r``) exit at angle ``phi``
    circulating ``sigma`` (+1 ccw): as :func:`.encode.arcs_rows` places its exit markers."""
    th = phi + sigma * 0.5 * math.pi
    x1, y1 = cx + r * math.cos(phi), cy + r * math.sin(phi)
    mid = 0.5 * (r + nav_r)
    th_m = th + sigma * math.radians(EXIT_LEAD_DEG)  # further round the turn
    mx = cx + mid * math.cos(phi) + EXIT_TARGET_DISTANCE_M * math.cos(th_m)
    my = cy + mid * math.sin(phi) + EXIT_TARGET_DISTANCE_M * math.sin(th_m)
    accept = quantize_acceptance_radius(min(255.0, math.ceil(math.hypot(mx - x1, my - y1) + EXIT_MARKER_MARGIN_M)),
                                        autopilot)
    rows.add(ROLE_TOUR_EXIT, MAV_CMD_NAV_WAYPOINT, mx, my, alt, p2=accept)


def touch_and_go(lo: dict) -> bool:
    """Whether the visit ``lo`` (a tour_rows loiter dict) has no turns and leaves where it arrives."""
    if lo["turns"] != 0 or "arrival" not in lo:
        return False
    s = math.remainder(lo["departure"] - lo["arrival"], 2.0 * math.pi)
    return abs(s) < 1e-6


def _clean(path: DubinsPath) -> DubinsPath:
    """``path`` without arcs too short to be a loiter (``encode.MIN_LOITER_SWEEP_DEG``), neighbours
    of one kind merged: an R of 0.3 deg between an L and a straight made the L's exit aim at an exit
    marker instead of the straight's end (25 m RMS on a tour leg)."""
    lim = math.radians(MIN_LOITER_SWEEP_DEG) * path.turn_radius
    segs: list = []
    for sg in path.segments:
        if sg.kind != "S" and sg.length < lim:
            continue
        if segs and segs[-1].kind == sg.kind:
            segs[-1] = type(sg)(sg.kind, segs[-1].length + sg.length)
        else:
            segs.append(sg)
    if len(segs) == len(path.segments):
        return path
    return DubinsPath(path.start, tuple(segs), path.turn_radius, path.direction)


def _join(a: DubinsPath, alt_a: Callable, b: DubinsPath, alt_b: Callable) -> tuple[DubinsPath, Callable]:
    """``a`` then ``b`` (which starts where ``a`` ends) as one path (its arcs of one circle are merged
    by :func:`_clean` before encoding), and its altitude along it (m above home at arc length m)."""
    import numpy as np

    segs = a.segments + b.segments
    la = a.length

    def alt(s):
        s = np.asarray(s, dtype=float)
        return np.where(s <= la, alt_a(np.minimum(s, la)), alt_b(np.maximum(s - la, 0.0)))
    return DubinsPath(a.start, tuple(segs), a.turn_radius, b.direction), alt


def tour_rows(legs: Sequence[DubinsPath], loiters: Sequence[dict], *, encoding: str, autopilot: str,
              alt_at: Callable[[int], Callable], arc_commanded_radius_m: Optional[float],
              arc_nav_radius_m: Optional[float], groundspeed_ms: float, sampler=None,
              end_hold: Optional[dict] = None) -> _Rows:
    """All rows after home. ``legs[k]`` ends on ``loiters[k]`` (dicts: x, y, r, nav_r, commanded,
    sigma, turns, alt, departure, loiter_time_s); a leg past the last loiter is the return leg,
    ending at ``end_hold`` (x, y, commanded, alt). ``alt_at(k)`` is leg k's altitude function."""
    rows = _Rows()
    k = 0
    while k < len(legs):
        k0, path, alt = k, legs[k], alt_at(k)
        while k + 1 < len(legs) and k < len(loiters) and touch_and_go(loiters[k]):
            path, alt = _join(path, alt, legs[k + 1], alt_at(k + 1))
            k += 1
        path = _clean(path)
        if encoding == "arcs":
            part, _ = arcs_rows(path, alt, arc_commanded_radius_m=arc_commanded_radius_m,
                                arc_nav_radius_m=arc_nav_radius_m, autopilot=autopilot,
                                lead_m=STRAIGHT_END_LEAD_S * groundspeed_ms)
        else:
            part, _ = waypoints_rows(sampler(k0, path) if k == k0 else sampler(k0, path, k))
        _extend(rows, part)
        if k >= len(loiters):
            break
        lo = loiters[k]
        last = k == len(loiters) - 1
        signed = lo["commanded"] if lo["sigma"] < 0 else -lo["commanded"]
        leaving = not last or end_hold is not None
        if autopilot == "ardupilot":
            rows.add(ROLE_TARGET, MAV_CMD_NAV_LOITER_TURNS, lo["x"], lo["y"], lo["alt"],
                     p1=quantize_loiter_turns(lo["turns"], autopilot), p3=signed, p4=1.0 if leaving else 0.0)
        else:
            rows.add(ROLE_TARGET, MAV_CMD_NAV_LOITER_TIME, lo["x"], lo["y"], lo["alt"],
                     p1=float(lo["loiter_time_s"]), p3=signed, p4=1.0 if leaving else 0.0)
        if not leaving:
            rows.add(ROLE_HOLD, MAV_CMD_NAV_LOITER_UNLIM, lo["x"], lo["y"], lo["alt"], p3=signed)
            break
        nxt = _clean(legs[k + 1])
        if not (nxt.segments and nxt.segments[0].kind == "S"):
            exit_marker(rows, lo["x"], lo["y"], lo["r"], lo["nav_r"], lo["departure"], lo["sigma"], lo["alt"],
                        autopilot)
        k += 1
    if end_hold is not None:
        rows.add(ROLE_HOLD, MAV_CMD_NAV_LOITER_UNLIM, end_hold["x"], end_hold["y"], end_hold["alt"],
                 p3=end_hold["commanded"])
    return rows


def tour_mission(rows: _Rows, frame, *, autopilot: str, home: Sequence[float]) -> tuple[Mission, tuple[str, ...]]:
    """The Mission (home placeholder first on ArduPilot) and the role of each item."""
    items = rows.items(frame)
    roles = list(rows.roles)
    if autopilot == "ardupilot":
        items.insert(0, home_item(home))
        roles.insert(0, "home")
    for it in items:
        vals = (it.param1, it.param2, it.param3, it.param4, it.lat_deg, it.lon_deg, it.alt_m)
        if not all(math.isfinite(v) for v in vals):  # pragma: no cover
            raise ValueError("internal error: a tour mission item holds NaN or inf")
    return Mission(items=tuple(items), autopilot=autopilot), tuple(roles)

