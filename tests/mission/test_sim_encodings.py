"""Fly both encodings on the embedded ArduPlane-like simulator and compare them with the plan.

Measured here (six routes, 22 m/s EAS at 684 m AMSL, 65 deg bank, NAVL1_PERIOD 15, the planner's
L1-limited turn radius of about 52 m): ``arcs`` 1.4-3.0 m RMS, 6.6-7.5 m max from the continuous
path; ``waypoints`` 3.4-17.7 m RMS, 13-39 m max. Hence ``arcs`` is the ArduPilot default.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from loiterpath.geo import LocalFrame
from loiterpath.mission import make_plan
from loiterpath.mission.planner import local_frame

sim_vehicle = pytest.importorskip("loiterpath.sim.vehicle")

HOME = (-35.363262, 149.165237, 584.0)
FRAME = LocalFrame(HOME[0], HOME[1])
AUTO = 10
ROUTES = [  # sensor east, north of the start (m), start compass heading (deg), circle radius (m)
    (800.0, 1500.0, 0.0, 150.0), (-1200.0, 300.0, 90.0, 120.0), (300.0, -900.0, 270.0, 200.0),
    (-600.0, -700.0, 45.0, 150.0), (1500.0, -200.0, 200.0, 120.0), (200.0, 600.0, 135.0, 150.0),
]


def _plan(route, encoding):
    sx, sy, hdg, radius = route
    slat, slon = FRAME.to_geodetic(0.0, 0.0)
    glat, glon = FRAME.to_geodetic(sx, sy)
    return make_plan(start_lat=float(slat), start_lon=float(slon), start_alt_m=100.0, heading_deg=hdg,
                     sensor_lat=float(glat), sensor_lon=float(glon), radius_m=radius, loiter_alt_m=100.0,
                     airspeed_ms=22.0, bank_limit_deg=65.0, home=HOME, turns=1, encoding=encoding)


def _deviation(plan) -> np.ndarray:
    """Distance (m) of the simulated track from the plan's path while it flies the path items."""
    v = sim_vehicle.SimVehicle(*HOME, airborne=(plan.start_lat, plan.start_lon, plan.start_alt_m,
                                                plan.start_heading_deg))
    v.load_mission(list(plan.mission.items))
    v.set_mode(AUTO)
    target_seq = plan.extra["item_roles"].index("target-loiter")
    frame = local_frame(plan.origin_lat, plan.origin_lon)
    pts = []
    while v.time_s < 2.0 * plan.expected_time_s + 20.0 and v.current_seq < target_seq:
        v.step(0.1)
        s = v.state()
        pts.append((s.lat, s.lon))
    assert v.current_seq >= target_seq, "the mission never reached the target loiter"
    a = np.asarray(pts)
    x, y = frame.to_local(a[:, 0], a[:, 1])
    path = plan.path.sample(1.0)[:, :2]
    return np.hypot(x[:, None] - path[None, :, 0], y[:, None] - path[None, :, 1]).min(axis=1)


@pytest.mark.parametrize("route", ROUTES)
def test_arcs_fly_the_plan_and_beat_waypoints(route):
    arcs = _plan(route, "arcs")
    d_arcs = _deviation(arcs)
    d_wps = _deviation(_plan(route, "waypoints"))
    rms_arcs = math.sqrt(float(np.mean(d_arcs ** 2)))
    rms_wps = math.sqrt(float(np.mean(d_wps ** 2)))
    assert rms_arcs < 4.0, (arcs.path.word, rms_arcs)
    assert d_arcs.max() < 10.0, (arcs.path.word, d_arcs.max())
    assert rms_arcs < rms_wps


@pytest.mark.parametrize("route", [(151.0, -50.0, 152.0, 150.0), (91.0, -171.0, 198.0, 150.0)])
def test_turn_reversal_keeps_arcs_and_flies_close(route):
    # RL / LR paths with short arcs: without a lead the arcs encoding overshoots the reversal and
    # can loop once more (59-70 m RMS measured before); leaving the loiter before the reversal
    # REVERSAL_LEAD_DEG early flies them at 3.5-4.0 m RMS (waypoints: 3.5-5.6 m on these two,
    # 3-27 m on ten random reversal paths where arcs flew 3.6-4.6 m)
    sx, sy, hdg, radius = route
    slat, slon = FRAME.to_geodetic(0.0, 0.0)
    glat, glon = FRAME.to_geodetic(sx, sy)
    plan = make_plan(start_lat=float(slat), start_lon=float(slon), start_alt_m=100.0, heading_deg=hdg,
                     sensor_lat=float(glat), sensor_lon=float(glon), radius_m=radius, loiter_alt_m=100.0,
                     airspeed_ms=22.0, bank_limit_deg=65.0, home=HOME)
    assert plan.path.word in ("RL", "LR")
    assert plan.encoding == "arcs" and any("reverses its turn" in n for n in plan.notes)
    d = _deviation(plan)
    assert math.sqrt(float(np.mean(d ** 2))) < 5.0 and d.max() < 8.0
