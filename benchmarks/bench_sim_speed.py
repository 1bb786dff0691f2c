"""How fast the embedded flight model runs: simulated seconds per wall-clock second on one core.

Flies a waypoint-then-loiter mission (with gusts and GPS noise, so every code path runs) for a
fixed amount of sim time, stepping like the MAVLink server does, and prints the ratio.

    .venv/bin/python benchmarks/bench_sim_speed.py [--sim-seconds 600] [--step 0.05] [--state-hz 10]
"""

from __future__ import annotations

import argparse
import sys
import time

from loiterpath.geo import LocalFrame
from loiterpath.mission.items import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT, MissionItem
from loiterpath.sim.vehicle import SimVehicle

HOME = (-35.363262, 149.165237, 584.0)


def run(sim_seconds: float, step_s: float, state_hz: float) -> float:
    """Return simulated seconds per wall second for ``sim_seconds`` of flight."""
    frame = LocalFrame(HOME[0], HOME[1])

    def at(command: int, x: float, y: float, **kw) -> MissionItem:
        lat, lon = frame.to_geodetic(x, y)
        return MissionItem(command, lat_deg=float(lat), lon_deg=float(lon), alt_m=100.0, **kw)

    lat0, lon0 = frame.to_geodetic(-500.0, 0.0)
    v = SimVehicle(*HOME, wind_ms=(4.0, -2.0), gust_ms=1.0, gps_noise_m=1.5, seed=1,
                   airborne=(float(lat0), float(lon0), 100.0, 90.0))
    v.load_mission([MissionItem(MAV_CMD_NAV_WAYPOINT, lat_deg=HOME[0], lon_deg=HOME[1]),
                    at(MAV_CMD_NAV_WAYPOINT, 600.0, 0.0), at(MAV_CMD_NAV_WAYPOINT, 600.0, 600.0),
                    at(MAV_CMD_NAV_LOITER_UNLIM, 0.0, 600.0, param3=-100.0)])
    v.set_mode(10)
    state_every = 1.0 / state_hz if state_hz > 0 else float("inf")
    next_state = 0.0
    t0 = time.perf_counter()
    while v.time_s < sim_seconds:
        v.step(step_s)
        if v.time_s >= next_state:
            v.state()
            next_state += state_every
    wall = time.perf_counter() - t0
    return sim_seconds / wall


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-seconds", type=float, default=600.0)
    ap.add_argument("--step", type=float, default=0.05, help="sim seconds per step() call")
    ap.add_argument("--state-hz", type=float, default=10.0, help="state() snapshots per sim second")
    a = ap.parse_args(argv)
    ratio = run(a.sim_seconds, a.step, a.state_hz)
    sys.stdout.write(f"{ratio:.0f} sim-seconds per wall-second "
                     f"({a.sim_seconds:.0f} s simulated, step {a.step} s, state() at {a.state_hz:g} Hz)\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
