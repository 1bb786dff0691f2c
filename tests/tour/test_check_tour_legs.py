"""The tour checker measures a leg as the single-sensor checker measures a transit: against the leg
continued by its loiter circle. Reproduction (ArduPlane SITL, `fly_tour` from straight flight): a
leg ending in a bank reversal into its loiter counted 30 m max while the aircraft flew 2-11 m
outside the circle, not yet on the tangent, because every sample before the capture was measured
against the leg's end point alone."""

from __future__ import annotations

import math

import numpy as np

from loiterpath.check import Track
from loiterpath.check.tour import check_tour
from loiterpath.geo import LocalFrame
from loiterpath.mission.tour_plan import Sensor, make_tour_plan

HOME = (-35.363262, 149.165237, 584.0)
FRAME = LocalFrame(HOME[0], HOME[1])
V_MS = 22.0
DT_S = 0.1


def _track(tour, outside_m: float, crab_deg: float, crab_s: float) -> Track:
    """The planned leg flown exactly, then ``crab_s`` round the circle ``outside_m`` out with the
    course ``crab_deg`` off the tangent (no capture yet), then two turns on the circle."""
    frame = tour.local_frame()
    leg = tour.legs[0]
    s = np.arange(0.0, leg.length, V_MS * DT_S)
    pts = leg.pose_at(s)
    xs, ys = list(pts[:, 0]), list(pts[:, 1])
    th = list(pts[:, 2])
    s0 = tour.sensors[0]
    cx, cy = (float(v) for v in frame.to_local(s0.lat, s0.lon))
    R = tour.circle_radius_m[0]
    sg = 1.0 if tour.directions[0] == "ccw" else -1.0
    ex, ey, _ = leg.end
    a = math.atan2(ey - cy, ex - cx)
    for k in range(int(round((crab_s + 2 * 2 * math.pi * R / V_MS) / DT_S))):
        crab = k * DT_S < crab_s
        r = R + (outside_m if crab else 0.0)
        a += sg * V_MS * DT_S / r
        xs.append(cx + r * math.cos(a))
        ys.append(cy + r * math.sin(a))
        th.append(a + sg * 0.5 * math.pi + (sg * math.radians(crab_deg) if crab else 0.0))
    t = np.arange(len(xs)) * DT_S
    lat, lon = frame.to_geodetic(np.array(xs), np.array(ys))
    heading = (90.0 - np.degrees(np.array(th))) % 360.0  # math -> compass
    return Track(t_s=t, lat=np.asarray(lat), lon=np.asarray(lon), alt_m=np.full(t.size, 100.0),
                 heading_deg=heading, source="synthetic")


def test_a_leg_is_measured_against_its_loiter_circle_past_its_end():
    lat, lon = FRAME.to_geodetic(600.0, 900.0)
    tour = make_tour_plan(start_lat=HOME[0], start_lon=HOME[1], start_alt_m=100.0, heading_deg=0.0,
                          sensors=[Sensor(float(lat), float(lon), 120.0, 1, "cw", 100.0)],
                          airspeed_ms=V_MS, bank_limit_deg=45.0, home=HOME)
    # 3 s on the circle 8 m out, 30 deg off the tangent (outside the capture's 20 deg): 66 m of
    # flight past the leg's end, which the leg's end point alone would count as error
    report = check_tour(tour, _track(tour, outside_m=8.0, crab_deg=30.0, crab_s=3.0), start_time_s=0.0)
    assert report.visits[0].captured
    leg = report.legs[0]
    assert leg.max_m <= 8.0 + 0.5, report.summary_text()
    assert report.passed, report.summary_text()
