"""Plan-building time (files excluded) for 1, 100 and 10,000 plans, per plan.

Run: ``.venv/bin/python benchmarks/bench_plan.py [--encoding arcs|waypoints] [--autopilot px4]``.
Starts are random (seeded) 0.5-5 km from the sensor with random headings; SITL-like aircraft
(22 m/s, 65 deg bank, NAVL1_PERIOD 15). Target: under 2 ms per plan.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from loiterpath.mission import make_plan
from loiterpath.mission.planner import local_frame

SENSOR = (-35.363262, 149.175237)
HOME = (-35.363262, 149.165237, 584.0)


def starts(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    frame = local_frame(*SENSOR)
    ang = rng.uniform(0, 2 * math.pi, n)
    dist = rng.uniform(500, 5000, n)
    lat, lon = frame.to_geodetic(dist * np.cos(ang), dist * np.sin(ang))
    return list(zip(np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist(), rng.uniform(0, 360, n).tolist()))


def bench(n: int, encoding: str | None, autopilot: str) -> float:
    cases = starts(n)
    t0 = time.perf_counter()
    for lat, lon, hdg in cases:
        make_plan(start_lat=lat, start_lon=lon, start_alt_m=100.0, heading_deg=hdg, sensor_lat=SENSOR[0],
                  sensor_lon=SENSOR[1], radius_m=150.0, loiter_alt_m=120.0, airspeed_ms=22.0,
                  bank_limit_deg=65.0, home=HOME, encoding=encoding, autopilot=autopilot)
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--encoding", choices=("arcs", "waypoints"), default=None)
    ap.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot")
    args = ap.parse_args()
    make_plan(start_lat=-35.355, start_lon=149.15, start_alt_m=100.0, heading_deg=0.0, sensor_lat=SENSOR[0],
              sensor_lon=SENSOR[1], radius_m=150.0, loiter_alt_m=120.0, airspeed_ms=22.0,
              bank_limit_deg=65.0)  # warm-up: imports, the cached frame
    enc = args.encoding or ("arcs" if args.autopilot == "ardupilot" else "waypoints")
    print(f"make_plan, {args.autopilot}, {enc} encoding (target < 2 ms per plan)")
    for n in (1, 100, 10_000):
        per = bench(n, args.encoding, args.autopilot)
        print(f"{n:>6} plans: {per * 1e3:7.3f} ms per plan  ({per * n:.3f} s total)")


if __name__ == "__main__":
    main()
