"""Plan a route to a loiter over a sensor and export it, offline, through the library.

Usage: python examples/export_mission.py OUT_FOLDER
Writes mission.waypoints (QGC WPL 110), mission.plan (QGroundControl), route.geojson,
route.kml and plan.json (the plan itself, what `loiterpath check` reads) into OUT_FOLDER.
"""

import sys
from pathlib import Path

from loiterpath import files
from loiterpath.mission import make_plan


def main(folder: str) -> None:
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    plan = make_plan(
        start_lat=-35.3550, start_lon=149.1500, start_alt_m=100.0, heading_deg=90.0,  # aircraft
        airspeed_ms=22.0, bank_limit_deg=65.0,                     # turn radius from these and L1
        sensor_lat=-35.363262, sensor_lon=149.175237, radius_m=120.0, loiter_alt_m=120.0,
        direction="either", turns=1, after="loiter", autopilot="ardupilot",  # arcs encoding
        home=(-35.363262, 149.165237, 584.0),                      # altitude AMSL for EAS2TAS
    )
    for name in ("mission.waypoints", "mission.plan", "route.geojson", "route.kml", "plan.json"):
        files.write(plan, out / name)
    print(f"{plan.path.word}: {plan.expected_length_m:.0f} m, {plan.expected_time_s:.0f} s, "
          f"{len(plan.mission)} items, loiter {plan.direction} {plan.circle_radius_m:.1f} m -> {out}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__.split("\n\n")[1])
    main(sys.argv[1])
