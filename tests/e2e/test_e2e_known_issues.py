"""Known defects found by the end-to-end work, pinned as strict xfails (they start passing, and so
fail here, once fixed: then drop the mark)."""

from __future__ import annotations

import pytest
from _e2e_support import HOME, SENSOR, SENSOR_FRAME

pytest.importorskip("loiterpath.sim.vehicle")


# Formerly a strict xfail: a short first arc (L 14 deg at rho 52 m) encoded as a 0-turn
# NAV_LOITER_TURNS, entered 5 deg off the planned heading, cost a whole extra circle (+15 s)
# because the exit heading passed before the L1 loop reported the loiter captured. Fixed in
# loiterpath.mission.encode: first arcs under MIN_FIRST_LOITER_SWEEP_DEG before a straight fly as
# a waypoint at the arc's end.
def test_short_first_arc_with_a_small_heading_error_costs_no_extra_circle():
    from loiterpath.mission import make_plan
    from loiterpath.sim.vehicle import SimVehicle

    lat, lon = (float(v) for v in SENSOR_FRAME.to_geodetic(-1200.0, -300.0))
    plan = make_plan(start_lat=lat, start_lon=lon, start_alt_m=100.0, heading_deg=90.0, sensor_lat=SENSOR[0],
                     sensor_lon=SENSOR[1], radius_m=150.0, loiter_alt_m=100.0, airspeed_ms=22.0,
                     bank_limit_deg=65.0, home=HOME, turns=1, direction="cw")
    assert plan.encoding == "arcs" and plan.path.word[0] == "L"
    assert plan.path.segments[0].length / plan.turn_radius_m < 0.5  # a short first arc (< 29 deg)
    v = SimVehicle(*HOME, airborne=(lat, lon, 100.0, 95.0))  # 5 deg right of the plan's heading
    v.load_mission(list(plan.mission.items))
    v.set_mode(10)
    target_seq = len(plan.mission.items) - 2  # the loiter at the sensor
    while v.time_s < plan.expected_time_s + 60.0 and v.current_seq < target_seq:
        v.step(0.1)
    assert v.current_seq >= target_seq
    assert v.time_s < plan.expected_time_s + 5.0, f"target loiter started at {v.time_s:.1f} s, " \
                                                   f"plan {plan.expected_time_s:.1f} s"
