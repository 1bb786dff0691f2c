"""Benchmark: time to check a 1-hour track sampled at 10 Hz (36 000 samples); target under 1 s.

Run: .venv/bin/python benchmarks/bench_check.py
"""

from __future__ import annotations

import math
import time

from loiterpath.check import check_track
from loiterpath.check.synthetic import ideal_track, plan_for_path
from loiterpath.dubins.path import DubinsPath, Segment

TARGET_S = 1.0


def main() -> int:
    rho, R, v = 50.0, 100.0, 22.0
    path = DubinsPath((-2350.0, -1650.0, 0.0), (Segment("S", 2400.0), Segment("L", rho * math.pi / 2),
                                                 Segment("S", 1600.0)), rho, "ccw")
    plan = plan_for_path(path, R, "ccw", groundspeed_ms=v)
    transit_s = path.length / v
    turns = (3600.0 - transit_s) * v / (2 * math.pi * R)
    track = ideal_track(plan, dt_s=0.1, loiter_turns=turns, noise_sigma_m=2.0, with_heading=False)
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        report = check_track(plan, track)
        best = min(best, time.perf_counter() - t0)
    print(f"check_track: {len(track)} samples over {track.duration_s / 3600:.2f} h at 10 Hz: "
          f"{best * 1000:.0f} ms (best of 5; target < {TARGET_S * 1000:.0f} ms) -> "
          f"{'OK' if best < TARGET_S else 'TOO SLOW'}; check {'passed' if report.passed else 'failed'}")
    return 0 if best < TARGET_S else 1


if __name__ == "__main__":
    raise SystemExit(main())
