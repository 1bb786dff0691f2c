"""Synthetic tracks whose errors are known exactly, for tests, benchmarks and examples.

:func:`ideal_track` flies a Plan perfectly (then perturbs it in known ways); :func:`plan_for_path`
wraps any local-frame path in a minimal Plan (mission: home, the path end, a loiter item).
Frames: the Plan's local frame (x east, y north, metres); times in seconds; headings compass degrees.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from ..dubins.path import DubinsPath
from ..geo import LocalFrame, math_to_compass
from ..mission.items import MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_WAYPOINT, Mission, MissionItem
from ..mission.plan import Plan
from .track import Track


def plan_for_path(path: DubinsPath, circle_radius_m: float, direction: str, origin=(-35.363262, 149.165237),
                  groundspeed_ms: float = 22.0, alt_m: float = 100.0, turns: float = 3.0,
                  commanded_radius_m: Optional[float] = None) -> Plan:
    """A Plan around ``path`` (local frame on ``origin``) ending on a circle of ``circle_radius_m``.

    Waypoints are the path's junctions at ``alt_m`` (m above home); expected time is length / speed.
    """
    frame = LocalFrame(*origin)
    j = np.asarray(path.junctions, dtype=float)
    lat, lon = frame.to_geodetic(j[:, 0], j[:, 1])
    wps = np.column_stack([np.atleast_1d(lat), np.atleast_1d(lon), np.full(j.shape[0], alt_m)])[1:]
    cmd_r = float(commanded_radius_m if commanded_radius_m is not None else circle_radius_m)
    signed = cmd_r if direction == "cw" else -cmd_r
    items = [MissionItem(MAV_CMD_NAV_WAYPOINT, lat_deg=origin[0], lon_deg=origin[1], alt_m=0.0)]
    items += [MissionItem(MAV_CMD_NAV_WAYPOINT, lat_deg=float(a), lon_deg=float(b), alt_m=float(c)) for a, b, c in wps]
    items.append(MissionItem(MAV_CMD_NAV_LOITER_TURNS, param1=turns, param3=signed,
                             lat_deg=origin[0], lon_deg=origin[1], alt_m=alt_m))
    slat, slon = frame.to_geodetic(path.start[0], path.start[1])
    return Plan(
        origin_lat=origin[0], origin_lon=origin[1], start_lat=float(slat), start_lon=float(slon), start_alt_m=alt_m,
        start_heading_deg=float(math_to_compass(path.start[2])), path=path, circle_radius_m=float(circle_radius_m),
        commanded_radius_m=cmd_r, direction=direction, turn_radius_m=path.turn_radius, airspeed_ms=groundspeed_ms,
        groundspeed_ms=groundspeed_ms, loiter_alt_m=alt_m, turns=turns, after="loiter", encoding="loiter-turns",
        autopilot="ardupilot", waypoints=wps, mission=Mission(tuple(items)), expected_length_m=path.length,
        expected_time_s=path.length / groundspeed_ms, home=(origin[0], origin[1], 584.0),
    )


def ideal_track(plan: Plan, dt_s: float = 0.1, loiter_turns: float = 2.0, *, offset_m: float = 0.0,
                loiter_radius_m: Optional[float] = None, loiter_direction: Optional[str] = None,
                noise_sigma_m: float = 0.0, alt_offset_m: float = 0.0, seed: int = 0,
                with_heading: bool = True, t0_s: float = 0.0, source: str = "synthetic") -> Track:
    """A track flying ``plan`` at its ground speed, sampled every ``dt_s`` seconds.

    Transit follows the path shifted ``offset_m`` metres to the left (negative: right) of travel, so
    its cross-track error is exactly ``|offset_m|`` (while ``|offset_m|`` < turn radius). Then
    ``loiter_turns`` turns of a circle of ``loiter_radius_m`` (default the plan's) in
    ``loiter_direction`` (default the plan's), starting at the bearing of the path's end.
    ``noise_sigma_m`` adds Gaussian noise of that standard deviation to x and y (seeded).
    Heading (course, compass degrees) and ground speed are included when ``with_heading``.
    """
    V = float(plan.groundspeed_ms)
    L = plan.path.length
    n_tr = int(math.floor(L / (V * dt_s))) + 1
    s = np.arange(n_tr) * V * dt_s
    p = plan.path.pose_at(s)
    th = p[:, 2]
    x = p[:, 0] + offset_m * np.cos(th + math.pi / 2)
    y = p[:, 1] + offset_m * np.sin(th + math.pi / 2)
    ex, ey, _ = plan.path.end
    R = float(loiter_radius_m if loiter_radius_m is not None else plan.circle_radius_m)
    d = loiter_direction or plan.direction
    k = 1.0 if d == "ccw" else -1.0
    phi0 = math.atan2(ey, ex)
    t_loit = loiter_turns * 2 * math.pi * R / V
    n_lo = int(math.floor(t_loit / dt_s))
    tl = (np.arange(n_lo) + 1) * dt_s + (n_tr - 1) * dt_s
    # continue in time after the transit's last sample, the loiter clock starting at the path end
    tau = tl - L / V
    phi = phi0 + k * V * np.clip(tau, 0, None) / R
    xl, yl = R * np.cos(phi), R * np.sin(phi)
    thl = phi + k * math.pi / 2
    t = np.concatenate([s / V, tl]) + t0_s
    X = np.concatenate([x, xl])
    Y = np.concatenate([y, yl])
    TH = np.concatenate([th, thl])
    if noise_sigma_m > 0:
        rng = np.random.default_rng(seed)
        X = X + rng.normal(0.0, noise_sigma_m, X.size)
        Y = Y + rng.normal(0.0, noise_sigma_m, Y.size)
    frame = LocalFrame(plan.origin_lat, plan.origin_lon)
    lat, lon = frame.to_geodetic(X, Y)
    alt = np.full(t.size, plan.loiter_alt_m + alt_offset_m)
    hdg = math_to_compass(TH) if with_heading else None
    gs = np.full(t.size, V) if with_heading else None
    return Track(t, np.asarray(lat), np.asarray(lon), alt, hdg, gs, alt + 584.0, source)
