"""Hand-made routes and missions for the flight-fidelity tests (SITL figures of
/work/shared/reference/ardupilot-flight.md), flown on :class:`loiterpath.sim.vehicle.SimVehicle`.

Local frame: x east, y north, metres, origin at home; math headings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from loiterpath.dubins.path import DubinsPath, Segment
from loiterpath.geo import LocalFrame
from loiterpath.mission.items import (
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_WAYPOINT,
    MissionItem,
)
from loiterpath.sim.atmosphere import eas2tas
from loiterpath.sim.l1 import loiter_command_for_radius, steady_loiter_radius
from loiterpath.sim.vehicle import SimVehicle

HOME = (-35.363262, 149.165237, 584.0)
ALT_REL = 100.0
FRAME = LocalFrame(HOME[0], HOME[1])
PLAN_RADIUS = 49.0
AUTO = 10


def item(command: int, x: float, y: float, alt: float = ALT_REL, **kw) -> MissionItem:
    lat, lon = FRAME.to_geodetic(x, y)
    return MissionItem(command, lat_deg=float(lat), lon_deg=float(lon), alt_m=alt, **kw)


def wp(x: float, y: float, alt: float = ALT_REL, **kw) -> MissionItem:
    return item(MAV_CMD_NAV_WAYPOINT, x, y, alt, **kw)


def home_item() -> MissionItem:
    return MissionItem(MAV_CMD_NAV_WAYPOINT, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=0.0)


def airborne_vehicle(x: float, y: float, theta: float, *, alt: float = ALT_REL, home=HOME, **kw) -> SimVehicle:
    """A vehicle flying at (x, y) local with math heading ``theta`` (rad), ``alt`` above home."""
    frame = FRAME if home == HOME else LocalFrame(home[0], home[1])
    lat, lon = frame.to_geodetic(x, y)
    hdg = (90.0 - math.degrees(theta)) % 360.0
    return SimVehicle(*home, airborne=(float(lat), float(lon), alt, hdg), **kw)


@dataclass
class Flight:
    t: np.ndarray      # s
    x: np.ndarray      # m east
    y: np.ndarray      # m north
    seq: np.ndarray    # current seq at each sample
    hdg: np.ndarray    # compass ground course, deg
    mode: np.ndarray
    events: list


def fly(v: SimVehicle, *, until_s: float, dt: float = 0.1, stop=None) -> Flight:
    """Step ``v`` every ``dt`` s until sim time ``until_s`` (or ``stop(v, events)`` is true)."""
    t, xs, ys, seqs, hdgs, modes, events = [], [], [], [], [], [], []
    while v.time_s < until_s:
        ev = v.step(dt)
        events.extend((v.time_s, e) for e in ev)
        s = v.state()
        t.append(s.time_s)
        xs.append(s.x_m)
        ys.append(s.y_m)
        seqs.append(s.current_seq)
        hdgs.append(math.degrees(math.atan2(s.ve, s.vn)) % 360.0)
        modes.append(s.mode)
        if stop is not None and stop(v, ev):
            break
    return Flight(np.array(t), np.array(xs), np.array(ys), np.array(seqs), np.array(hdgs), np.array(modes), events)


# --- loiter radius -----------------------------------------------------------------------
def flown_loiter_radius(radius_cmd: float, *, params=None, home=HOME, settle_s: float = 300.0,
                        measure_s: float = 120.0, direction: int = 1, model=None) -> tuple[float, float]:
    """Mean and standard deviation of the distance to the centre once settled, for a
    NAV_LOITER_UNLIM of ``radius_cmd`` (m) 1 km east of where the vehicle starts."""
    frame = LocalFrame(home[0], home[1])
    v = airborne_vehicle(0.0, 0.0, 0.0, home=home, params=params, model=model)
    clat, clon = frame.to_geodetic(1000.0, 0.0)
    v.load_mission([MissionItem(MAV_CMD_NAV_WAYPOINT, lat_deg=home[0], lon_deg=home[1]),
                    MissionItem(MAV_CMD_NAV_LOITER_UNLIM, param3=direction * radius_cmd, lat_deg=float(clat),
                                lon_deg=float(clon), alt_m=ALT_REL)])
    v.set_mode(AUTO)
    f = fly(v, until_s=settle_s + measure_s)
    m = f.t > settle_s
    d = np.hypot(f.x[m] - 1000.0, f.y[m])
    return float(d.mean()), float(d.std())


# --- Dubins routes -----------------------------------------------------------------------
def _arc(kind: str, angle_deg: float) -> Segment:
    return Segment(kind, math.radians(angle_deg) * PLAN_RADIUS)


LEAD_IN_M = 300.0

#: Six hand-made routes: a 300 m lead-in straight (the aircraft is established on it, as when it
#: leaves a holding point), then turn, straight, turn, final straight (C S C S).
ROUTES: tuple[DubinsPath, ...] = tuple(
    DubinsPath((0.0, 0.0, th), (Segment("S", LEAD_IN_M),) + segs, PLAN_RADIUS)
    for th, segs in (
        (0.0, (_arc("L", 90), Segment("S", 500), _arc("R", 120), Segment("S", 400))),
        (1.0, (_arc("R", 180), Segment("S", 300), _arc("L", 90), Segment("S", 400))),
        (2.0, (_arc("L", 225), Segment("S", 400), _arc("L", 135), Segment("S", 400))),
        (3.0, (_arc("R", 100), Segment("S", 800), _arc("R", 200), Segment("S", 400))),
        (4.0, (_arc("R", 135), Segment("S", 250), _arc("L", 250), Segment("S", 400))),
        (5.0, (_arc("L", 160), Segment("S", 600), _arc("R", 100), Segment("S", 400))),
    )
)


def sampled_mission(path: DubinsPath, step: float = 25.0) -> list[MissionItem]:
    """Waypoints every ``step`` m along each arc (and at its end), one at the end of each straight."""
    items = [home_item()]
    s0 = 0.0
    for seg in path.segments:
        if seg.kind == "S":
            marks = [seg.length]
        else:
            n = max(int(math.ceil(seg.length / step - 1e-9)), 1)
            marks = [min(k * step, seg.length) for k in range(1, n)] + [seg.length]
        for s in marks:
            x, y, _ = path.pose_at(s0 + s)[0]
            items.append(wp(x, y))
        s0 += seg.length
    return items


def predicted_flown_radius(radius_cmd: float, *, speed_tas: float, period_s: float = 15.0,
                           e2t: float = 1.0) -> float:
    """Steady loiter radius of the simulator for a commanded radius (closed form of its loop)."""
    return steady_loiter_radius(radius_cmd, speed_tas_ms=speed_tas, eas2tas=e2t, period_s=period_s)


def command_for_flown_radius(radius_flown: float, *, speed_tas: float, period_s: float = 15.0,
                             e2t: float = 1.0) -> float:
    """Inverse of :func:`predicted_flown_radius` above its minimum (m, before storage rounding)."""
    return loiter_command_for_radius(radius_flown, speed_tas_ms=speed_tas, eas2tas=e2t, period_s=period_s)


def arcs_mission(path: DubinsPath, radius_cmd: float, xtrack_exit: bool = True) -> list[MissionItem]:
    """Each turn a 0-turn NAV_LOITER_TURNS at its centre (signed ``radius_cmd``: + clockwise for
    "R"), each straight a NAV_WAYPOINT at its end."""
    items = [home_item()]
    centers = path.arc_centers()
    poses = path.junctions
    for i, seg in enumerate(path.segments):
        if seg.kind == "S":
            x, y, _ = poses[i + 1]
            items.append(wp(x, y))
        else:
            cx, cy = centers[i]
            sign = 1.0 if seg.kind == "R" else -1.0
            items.append(item(MAV_CMD_NAV_LOITER_TURNS, cx, cy, param1=0.0, param3=sign * radius_cmd,
                              param4=1.0 if xtrack_exit else 0.0))
    return items


def path_crosstrack(path: DubinsPath, f: Flight, mask: np.ndarray) -> np.ndarray:
    """Distance (m) of each masked track sample to the continuous path (sampled every 0.5 m)."""
    pts = path.sample(0.5)[:, :2]
    tx, ty = f.x[mask], f.y[mask]
    out = np.empty(tx.size)
    for i in range(0, tx.size, 256):
        dx = tx[i:i + 256, None] - pts[None, :, 0]
        dy = ty[i:i + 256, None] - pts[None, :, 1]
        out[i:i + 256] = np.sqrt((dx * dx + dy * dy).min(axis=1))
    return out


def fly_route(path: DubinsPath, mission: list[MissionItem], *, limit_s: float | None = None, **kw):
    """Fly ``mission`` from the path's start pose; return (flight, cross-track samples) from 60 m
    before the end of the lead-in straight to the completion of the last item (the path's end)."""
    x0, y0, th0 = path.start
    v = airborne_vehicle(x0, y0, th0, **kw)
    v.load_mission(mission)
    v.set_mode(AUTO)
    last = len(mission) - 1
    if limit_s is None:
        limit_s = path.length / 20.0 + 120.0
    f = fly(v, until_s=limit_s, stop=lambda veh, ev: any(e.kind == "reached" and e.seq == last for e in ev))
    x0, y0, th0 = path.start
    along = (f.x - x0) * math.cos(th0) + (f.y - y0) * math.sin(th0)
    started = np.maximum.accumulate(along >= LEAD_IN_M - 60.0)
    return f, path_crosstrack(path, f, started)


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a * a)))


def sim_tas(alt_amsl: float = HOME[2] + ALT_REL, cruise_eas: float = 22.0) -> float:
    return cruise_eas * eas2tas(alt_amsl)
