"""Route a flying aircraft to a loiter over a sensor through the library (what `loiterpath fly` does).

Run:  .venv/bin/python examples/route_to_sensor.py [CONNECTION]
Without CONNECTION it starts the embedded simulator with the aircraft airborne at its home.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from loiterpath.fly import fly_to_sensor
from loiterpath.link import LinkError, connect

HOME = (-35.363262, 149.165237, 584.0)          # lat, lon (deg), alt AMSL (m)
SENSOR = (HOME[0] + 0.0135, HOME[1] + 0.0055)   # about 1.6 km north-north-east


def main(url: str | None) -> int:
    sim = None
    if url is None:
        from loiterpath.sim import start_simulator
        sim = start_simulator(home=HOME, speedup=20.0, airborne=(HOME[0], HOME[1], 100.0, 90.0))
        url = sim.connection_string
    out = Path(tempfile.mkdtemp(prefix="route-"))
    try:
        with connect(url, timeout_s=10.0) as link:            # waits for the vehicle's HEARTBEAT
            print(f"connected: {link}")
            result = fly_to_sensor(link, sensor_lat=SENSOR[0], sensor_lon=SENSOR[1], radius_m=150.0,
                                   loiter_alt_m=100.0, direction="cw", turns=1,
                                   record_tlog=out / "track.tlog")
    except LinkError as exc:                                  # says whether the mission may be partial
        print(f"failed: {exc}")
        return 1
    finally:
        if sim is not None:
            sim.stop()
    plan = result.plan
    print(f"plan {plan.path.word}: {plan.expected_length_m:.0f} m, {len(plan.mission.items)} items, "
          f"{plan.direction} circle R {plan.circle_radius_m:.0f} m")
    print(f"upload {result.upload.upload_s:.3f} s + verify {result.upload.verify_s:.3f} s (verified)")
    print(f"latency predicted {result.latency.total_s:.3f} s, actual {result.actual_latency_s:.3f} s")
    print("captured" if result.captured else "NOT captured", f"track: {result.track_path}")
    if result.report is not None:
        print(result.report.summary_text())
    return 0 if result.captured else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else None))
