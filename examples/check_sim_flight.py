"""Fly a plan on the embedded simulator's flight model, save the track, and check it.

Run: .venv/bin/python examples/check_sim_flight.py OUTDIR
Writes OUTDIR/plan.json, OUTDIR/track.csv; then try:
  loiterpath check --plan OUTDIR/plan.json --track OUTDIR/track.csv -o OUTDIR/report.json --plot OUTDIR/report.png
"""

from __future__ import annotations

import math
import sys
from pathlib import Path


from loiterpath.atomic import write_text_atomic
from loiterpath.check import Track
from loiterpath.geo import LocalFrame
from loiterpath.mission.planner import make_plan
from loiterpath.sim.vehicle import SimVehicle

HOME = (-35.363262, 149.165237, 584.0)  # ArduPilot SITL's default home (lat, lon, alt AMSL)


def main(out: Path) -> int:
    out.mkdir(parents=True, exist_ok=True)
    frame = LocalFrame(HOME[0], HOME[1])
    slat, slon = frame.to_geodetic(0.0, 0.0)
    glat, glon = frame.to_geodetic(800.0, 1500.0)  # the sensor: 800 m east, 1500 m north
    plan = make_plan(start_lat=float(slat), start_lon=float(slon), start_alt_m=100.0, heading_deg=0.0,
                     sensor_lat=float(glat), sensor_lon=float(glon), radius_m=150.0, loiter_alt_m=100.0,
                     airspeed_ms=22.0, bank_limit_deg=45.0, home=HOME, turns=2)
    write_text_atomic(out / "plan.json", plan.to_json() + "\n")
    v = SimVehicle(*HOME, airborne=(plan.start_lat, plan.start_lon, plan.start_alt_m, plan.start_heading_deg))
    v.load_mission(list(plan.mission.items))
    v.set_mode(10)  # AUTO
    until = plan.expected_time_s * 1.5 + 2.5 * 2 * math.pi * plan.circle_radius_m / plan.groundspeed_ms
    track = Track.from_states(v.run(until, 0.1), source="sim")
    track.save_csv(out / "track.csv")
    print(f"wrote {out / 'plan.json'} and {out / 'track.csv'} ({len(track)} samples)")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else "check-example")))
