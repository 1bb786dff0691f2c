"""Plan a data-collection tour over five sensors through the library and export it.

Run: ``.venv/bin/python examples/tour.py [OUTDIR]``: writes tour.waypoints, tour.plan, tour.json,
tour.geojson, tour.kml and tour.png (with matplotlib), and prints the order and length.
"""

import sys
from pathlib import Path

from loiterpath.mission.tour_plan import Sensor, make_tour_plan
from loiterpath.tour.export import write_tour

sensors = [  # lat, lon (deg), flown radius (m), turns, direction, altitude above home (m)
    Sensor(-35.352, 149.178, 150, 2, "ccw", 100),
    Sensor(-35.360, 149.190, 150, 1, "either", 120),
    Sensor(-35.370, 149.170, 120, 1, "cw", 100),
    Sensor(-35.345, 149.160, 150, 0, "either", 100),
    Sensor(-35.355, 149.200, 150, 1, "either", 100),
]
tour = make_tour_plan(start_lat=-35.3632, start_lon=149.1652, start_alt_m=120, heading_deg=250,
                      sensors=sensors, airspeed_ms=22, bank_limit_deg=45, end="return",
                      home=(-35.363262, 149.165237, 584.0))
out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
names = ["tour.waypoints", "tour.plan", "tour.json", "tour.geojson", "tour.kml", "tour.png"]
write_tour(tour, [out / n for n in names])
print(f"{tour.length_m:,.0f} m, {tour.method}{' (proven optimum)' if tour.proven else ''}")
for k, (i, d) in enumerate(zip(tour.order, tour.directions)):
    print(f"visit {k + 1}: sensor {i + 1} {d}, {sensors[i].turns:g} turns")
