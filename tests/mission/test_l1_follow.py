"""Fly the sampled waypoints through a simple L1 follower and bound the deviation from the path.

Stated bound (the L1 loop, not the sampling, limits it): at 22 m/s with NAVL1_PERIOD 15 /
damping 0.75 (L1 = 79 m), 65 deg bank and the planner's L1-limited turn radius (about 52 m, see
loiterpath.mission.turn_radius), the follower stays within 0.4 L1 (32 m) of the continuous path
everywhere and within 0.2 L1 (16 m) RMS on every route; with 60 m turns within 0.35 L1 (28 m).
Measured over these 16 routes: worst 27 m / 25 m, RMS 2-12 m (the worst on the shortest routes,
where the first turn's overshoot is most of the path). This matches the SITL figures for
waypoints (25-50 m max, 9-34 m RMS on 49 m arcs), and is why ``arcs`` is the ArduPilot default.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from l1_follower import deviation_from_path, follow
from loiterpath.mission import make_plan
from loiterpath.mission.planner import local_frame
from loiterpath.mission.turn_radius import l1_distance_m

SENSOR = (-35.363262, 149.175237)
L1 = l1_distance_m(22.0, 15.0, 0.75)


def _routes(n, seed):
    rng = np.random.default_rng(seed)
    frame = local_frame(*SENSOR)
    for _ in range(n):
        ang = rng.uniform(0, 2 * math.pi)
        d = rng.uniform(600, 2500)
        lat, lon = frame.to_geodetic(d * math.cos(ang), d * math.sin(ang))
        yield float(lat), float(lon), float(rng.uniform(0, 360))


@pytest.mark.parametrize("turn_radius,max_frac,rms_frac", [(None, 0.4, 0.2), (60.0, 0.35, 0.2)])
def test_l1_follower_stays_near_the_path(turn_radius, max_frac, rms_frac):
    frame = local_frame(*SENSOR)
    worst = 0.0
    for lat, lon, hdg in [*_routes(8, seed=11), *_routes(8, seed=12)]:
        kw = dict(start_lat=lat, start_lon=lon, start_alt_m=100.0, heading_deg=hdg, sensor_lat=SENSOR[0],
                  sensor_lon=SENSOR[1], radius_m=150.0, loiter_alt_m=100.0, airspeed_ms=22.0,
                  encoding="waypoints")
        if turn_radius is None:
            kw["bank_limit_deg"] = 65.0
        else:
            kw["turn_radius_m"] = turn_radius
        plan = make_plan(**kw)
        x, y = frame.to_local(plan.waypoints[:, 0], plan.waypoints[:, 1])
        track = follow(plan.path.start, np.column_stack([x, y]), speed_ms=22.0, l1_period_s=15.0,
                       bank_deg=65.0)
        # it got there: the track ends at the arrival point
        assert math.hypot(*(track[-1] - np.asarray(plan.path.end[:2]))) < 25.0
        dev = deviation_from_path(track, plan.path)
        assert np.sqrt(np.mean(dev ** 2)) <= rms_frac * L1, (plan.path.word, dev.max())
        worst = max(worst, float(dev.max()))
    assert worst <= max_frac * L1
