"""Arrival benchmark: time to loiter capture, planned Dubins mission against a naive one.

Per scenario (calm air unless ``--wind``), on the embedded flight model (``SimVehicle`` stepped
directly: no link, so no latency, and deterministic), from the same airborne start:

* **plan**: ``make_plan`` from the start pose, its mission flown in AUTO, the track checked with
  ``check_track`` (capture = on the flown circle within max(8 %, 5 m), course within 20 deg of the
  tangent in the planned direction, held 5 s);
* **naive**: a single ``NAV_LOITER_TURNS`` (1 turn, the requested radius commanded as is, the
  plan's direction) at the sensor: what a ground station without a planner would upload. Its
  capture uses the same rule on the circle it actually flies (its median radius after capture).

Columns: ideal = the plan's expected time (s), flown = the plan's flown time to capture, naive =
the naive mission's; x-track RMS (m) of the transit; R flown/asked (m) and its error (%); arrival
= flown / ideal. Targets (calm air): flown <= naive, x-track RMS < 5 m, |R error| < 3 %, |arrival
- 1| < 10 %; a missed target is marked with ``!``.

    .venv/bin/python benchmarks/bench_arrival.py [--wind E,N] [--speed-check]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "e2e"))

from _e2e_support import ALT_M, HOME, SCENARIOS, SENSOR, SENSOR_FRAME  # noqa: E402

from loiterpath.check import Track, check_track  # noqa: E402
from loiterpath.mission import make_plan  # noqa: E402
from loiterpath.mission.items import MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT, Mission, MissionItem  # noqa: E402
from loiterpath.sim.vehicle import SimVehicle  # noqa: E402

AUTO = 10


def _start(sc):
    """Airborne start pose (lat, lon, alt, compass heading) of a scenario: the straight start, or
    the north point of the hold circle flying its tangent."""
    if sc.hold_radius_m is None:
        e, n = sc.start_en
        hdg = sc.heading_deg
    else:
        e, n = sc.start_en[0], sc.start_en[1] + abs(sc.hold_radius_m) * 1.05 + 10.0
        hdg = 90.0 if sc.hold_radius_m > 0 else 270.0
    lat, lon = SENSOR_FRAME.to_geodetic(e, n)
    return float(lat), float(lon), ALT_M, hdg


def _fly(mission_items, start, wind, seconds, dt=0.1):
    v = SimVehicle(*HOME, airborne=start, wind_ms=wind)
    v.load_mission(list(mission_items))
    v.set_mode(AUTO)
    rows = []
    while v.time_s < seconds:
        v.step(dt)
        s = v.state()
        rows.append((s.time_s, s.lat, s.lon, s.rel_alt_m, math.degrees(math.atan2(s.ve, s.vn)) % 360.0,
                     s.groundspeed_ms, s.alt_amsl_m))
    a = np.asarray(rows)
    return Track(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5], a[:, 6], source="sim")


def _capture_on_flown_circle(track: Track, direction: str, hold_s: float = 5.0):
    """First time (s since start) the track holds its own flown circle (median radius over the
    last turn) within max(8 %, 5 m), course within 20 deg of the tangent, for ``hold_s``."""
    x, y = SENSOR_FRAME.to_local(track.lat, track.lon)
    r = np.hypot(x, y)
    tail = r[int(len(r) * 0.7):]
    R = float(np.median(tail))
    band = max(0.08 * R, 5.0)
    az = np.degrees(np.arctan2(x, y))  # compass bearing from the centre
    tangent = az + (90.0 if direction == "cw" else -90.0)
    err = (track.heading_deg - tangent + 180.0) % 360.0 - 180.0
    ok = (np.abs(r - R) <= band) & (np.abs(err) <= 20.0)
    t = track.t_s - track.t_s[0]
    since = None
    for i in range(len(t)):
        if ok[i]:
            since = t[i] if since is None else since
            if t[i] - since >= hold_s:
                return since, R
        else:
            since = None
    return None, R


def run(scenarios, wind=(0.0, 0.0)):
    rows = []
    for sc in scenarios:
        start = _start(sc)
        w = wind if wind is not None else sc.wind_en
        kw = dict(airspeed_ms=22.0, bank_limit_deg=65.0) if sc.turn_radius_m is None else dict(
            turn_radius_m=sc.turn_radius_m, airspeed_ms=22.0)
        plan = make_plan(start_lat=start[0], start_lon=start[1], start_alt_m=ALT_M, heading_deg=start[3],
                         sensor_lat=SENSOR[0], sensor_lon=SENSOR[1], radius_m=sc.radius_m, loiter_alt_m=ALT_M,
                         direction=sc.direction, turns=1, wind_ms=w, home=HOME, **kw)
        turn_t = 2 * math.pi * plan.circle_radius_m / plan.groundspeed_ms
        secs = plan.expected_time_s * 2.0 + 2.5 * turn_t + 30.0
        track = _fly(plan.mission.items, start, w, secs)
        rep = check_track(plan, track, start_time_s=track.t_s[0])
        lo, tr = rep.metrics.loiter, rep.metrics.transit
        sign = 1.0 if plan.direction == "cw" else -1.0
        naive = Mission((MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2]),
                         MissionItem(MAV_CMD_NAV_LOITER_TURNS, param1=1.0, param3=sign * round(sc.radius_m),
                                     lat_deg=SENSOR[0], lon_deg=SENSOR[1], alt_m=ALT_M),
                         # not part of the naive mission's arrival: keeps it circling (not RTL) so
                         # that its flown radius can be measured
                         MissionItem(MAV_CMD_NAV_LOITER_UNLIM, param3=sign * round(sc.radius_m),
                                     lat_deg=SENSOR[0], lon_deg=SENSOR[1], alt_m=ALT_M)))
        ntrack = _fly(naive.items, start, w, max(secs, 240.0))
        ncap, nR = _capture_on_flown_circle(ntrack, plan.direction)
        rows.append(dict(name=sc.name, word=plan.path.word, enc=plan.encoding, ideal=plan.expected_time_s,
                         flown=lo.capture_time_s if lo.captured else None, naive=ncap,
                         rms=tr.xtrack_rms_m, R=lo.radius_mean_m, asked=sc.radius_m, naive_R=nR,
                         passed=rep.passed, failed=rep.failed))
    return rows


def _fmt(v, f="{:.1f}"):
    return "-" if v is None else f.format(v)


def print_table(rows, calm=True, out=sys.stdout):
    out.write(f"{'scenario':30s} {'path':4s} {'enc':9s} {'ideal':>6s} {'flown':>7s} {'naive':>7s} "
              f"{'xtRMS':>6s} {'R flown/asked':>14s} {'R err':>7s} {'arrival':>8s} {'naiveR':>7s}  check\n")
    missed = 0
    for r in rows:
        flags = []
        slow = r["flown"] is None or (r["naive"] is not None and r["flown"] > r["naive"])
        xt = r["rms"] > 5.0
        rerr = None if r["R"] is None else 100.0 * (r["R"] - r["asked"]) / r["asked"]
        rbad = rerr is None or abs(rerr) > 3.0
        arr = None if r["flown"] is None else r["flown"] / r["ideal"]
        abad = arr is None or abs(arr - 1.0) > 0.10
        m = lambda bad: "!" if (bad and calm) else " "  # noqa: E731
        missed += sum((slow, xt, rbad, abad)) if calm else 0
        out.write(f"{r['name']:30s} {r['word']:4s} {r['enc']:9s} {r['ideal']:6.1f} {_fmt(r['flown']):>6s}{m(slow)} "
                  f"{_fmt(r['naive']):>6s}  {r['rms']:5.1f}{m(xt)} {_fmt(r['R']):>6s}/{r['asked']:<6.0f}  "
                  f"{_fmt(rerr, '{:+.1f}'):>5s}%{m(rbad)} {_fmt(arr, '{:.2f}'):>7s}{m(abad)} {_fmt(r['naive_R']):>7s}  "
                  f"{'pass' if r['passed'] else 'FAIL ' + ','.join(r['failed'])}\n")
    if calm:
        out.write(f"targets missed: {missed} ('!')\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wind", default=None, metavar="E,N",
                    help="fly every scenario in this wind (m/s); default: calm scenarios in calm air")
    a = ap.parse_args(argv)
    if a.wind is None:
        scs = [s for s in SCENARIOS if s.wind_en == (0.0, 0.0)]
        rows = run(scs, (0.0, 0.0))
        print("calm air, embedded flight model (SimVehicle), 1 turn; times in s from the start")
        print_table(rows, calm=True)
    else:
        wind = tuple(float(v) for v in a.wind.split(","))
        rows = run(SCENARIOS, wind)
        print(f"wind {wind} m/s (east, north), embedded flight model, 1 turn")
        print_table(rows, calm=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
