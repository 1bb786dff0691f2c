"""A 5-sensor tour flown on the embedded simulator (ArduPlane's L1 and loiter logic) and, with
ARDUPLANE set, on real ArduPlane SITL: every loiter captured in order, in its planned direction,
with its turns; transit cross-track within the single-sensor limits on every leg."""

from __future__ import annotations

import dataclasses
import time

import pytest

from loiterpath.check import Track
from loiterpath.check.tour import check_tour, plot_tour
from loiterpath.geo import LocalFrame
from loiterpath.mission.tour_plan import Sensor, make_tour_plan

HOME = (-35.363262, 149.165237, 584.0)
FRAME = LocalFrame(HOME[0], HOME[1])
# sensors (m east, north of home): radius, turns, direction; a compact field (~5 min of flight)
FIELD = [((700.0, 900.0), 150.0, 1, "ccw"), ((1500.0, 500.0), 120.0, 1, "either"),
         ((1300.0, 1500.0), 150.0, 0, "either"), ((300.0, 1800.0), 130.0, 1, "cw"),
         ((-400.0, 1000.0), 150.0, 1, "either")]
START_EN = (0.0, 300.0)  # start over the field's south-west, heading north


def _ll(e, n):
    lat, lon = FRAME.to_geodetic(e, n)
    return float(lat), float(lon)


def _tour(start_en=START_EN, heading=0.0):
    sensors = [Sensor(*_ll(*en), r, t, d, 100.0) for en, r, t, d in FIELD]
    lat, lon = _ll(*start_en)
    return make_tour_plan(start_lat=lat, start_lon=lon, start_alt_m=100.0, heading_deg=heading, sensors=sensors,
                          airspeed_ms=22.0, bank_limit_deg=45.0, home=HOME)


def _takeoff_and_line(*north_m: float) -> tuple:
    """Mission items: a takeoff at home, then waypoints on the line north through START_EN, at
    ``north_m`` (m) from it, 100 m up."""
    from loiterpath.mission.items import (
        MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT as F, MissionItem,
    )

    items = [MissionItem(MAV_CMD_NAV_TAKEOFF, frame=F, param1=15.0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=100.0)]
    for d in north_m:
        lat, lon = _ll(START_EN[0], START_EN[1] + d)
        items.append(MissionItem(MAV_CMD_NAV_WAYPOINT, frame=F, lat_deg=lat, lon_deg=lon, alt_m=100.0))
    return tuple(items)


def _take_off(link, mission) -> None:
    """Upload ``mission`` (verified), start it in AUTO and arm."""
    from loiterpath.demo import arm_with_retry
    from loiterpath.link import request_telemetry, set_current, set_mode, upload

    request_telemetry(link, 10.0)
    assert upload(link, mission).verified
    set_current(link, 1)
    set_mode(link, "AUTO")
    arm_with_retry(link, timeout_s=120.0, mode="AUTO")


def _assert_flown(tour, report):
    assert report.passed, report.summary_text()
    assert [v.sensor - 1 for v in report.visits] == list(tour.order)
    for v, planned in zip(report.visits, tour.directions):
        assert v.captured and v.direction_flown == planned
    for v in report.visits[:-1]:
        assert v.turns_flown >= v.turns_planned - 0.1
    assert len(report.legs) == len(tour.order)


def test_tour_flown_on_the_embedded_simulator(tmp_path):
    from loiterpath.sim.vehicle import SimVehicle

    tour = _tour()
    assert tour.proven or tour.extra["refined_gain_m"] > 0.0  # refined on the flown legs
    v = SimVehicle(*HOME, airborne=(tour.start[0], tour.start[1], tour.start[2], tour.start[3]))
    v.load_mission(list(tour.mission.items))
    v.set_mode(10)  # AUTO
    track = Track.from_states(v.run(tour.time_s * 1.2 + 120.0, 0.2), source="sim")
    report = check_tour(tour, track)
    _assert_flown(tour, report)
    plot_tour(tour, track, report, tmp_path / "tour.png")
    # the checker catches a wrong order: the same flight against the tour flown backwards fails
    swapped = dataclasses.replace(tour, order=tour.order[::-1], directions=tour.directions[::-1],
                                  circle_radius_m=tour.circle_radius_m[::-1])
    assert not check_tour(tour=swapped, track=track).passed


@pytest.mark.sitl
@pytest.mark.slow
def test_tour_flown_on_arduplane(arduplane_sitl, tmp_path):
    """Take off, fly a line to the tour's start pose (A -> B, heading north), then the tour."""
    from loiterpath.check.live import record_live
    from loiterpath.link import connect
    from loiterpath.mission.items import Mission

    tour = _tour()
    items = tour.mission.items
    mission = Mission((items[0],) + _takeoff_and_line(-500.0, 0.0) + items[1:], autopilot="ardupilot")
    speedup = arduplane_sitl.speedup
    flight_s = 150.0 + tour.time_s * 1.15 + 60.0  # takeoff and the line, the tour, margin
    with connect(arduplane_sitl.connection_string, timeout_s=30.0) as link:
        _take_off(link, mission)
        log = record_live(link, flight_s / speedup + 10.0, download_mission=False,
                          tlog_path=tmp_path / "tour.tlog")
    report = check_tour(tour, log.track)
    plot_tour(tour, log.track, report, tmp_path / "tour.png")
    _assert_flown(tour, report)


@pytest.mark.sitl
@pytest.mark.slow
def test_fly_tour_from_straight_flight_on_arduplane(arduplane_sitl_handover, tmp_path):
    """The product's flow on the real autopilot: ArduPlane flies a line north through the tour's
    start in AUTO, ``fly_tour`` plans the tour for the hand-over moment, switches and checks it.
    Every visit in order and direction, and every leg within the single-sensor transit targets
    (RMS 5 m, max 15 m); measured at speed-up 5: legs 1.4-3.1 m RMS, 4.1-11.3 m max."""
    from loiterpath.fly_tour import fly_tour
    from loiterpath.link import connect
    from loiterpath.mission.items import MAV_CMD_NAV_WAYPOINT, Mission, MissionItem

    sitl = arduplane_sitl_handover
    sensors = [Sensor(*_ll(*en), r, t, d, 100.0) for en, r, t, d in FIELD]
    home = MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2])
    line = Mission((home,) + _takeoff_and_line(-1500.0, -900.0, 3000.0), autopilot="ardupilot")
    with connect(sitl.connection_string, timeout_s=30.0) as link:
        _take_off(link, line)
        deadline = time.monotonic() + 900.0 / sitl.speedup + 60.0
        while True:  # on the line north, lined up, 150 m before the tour's start point
            assert time.monotonic() < deadline, "ArduPlane did not line up on the line north"
            msg = link.recv_match("GLOBAL_POSITION_INT", 1.0)
            if msg is None:
                continue
            e, n = (float(v) for v in FRAME.to_local(msg.lat / 1e7, msg.lon / 1e7))
            if n > START_EN[1] - 150.0 and abs(e - START_EN[0]) < 8.0 and msg.relative_alt > 90_000:
                break
        res = fly_tour(link, sensors=sensors, record_tlog=tmp_path / "tour.tlog")
    assert res.upload.verified and res.completed
    assert res.start_error is not None and res.start_error.distance_m <= 5.0, res.start_error
    report = res.report
    assert report is not None and report.passed, report.summary_text()
    assert [v.sensor - 1 for v in report.visits] == list(res.tour.order)
    assert [v.direction_flown for v in report.visits] == list(res.tour.directions)
    assert len(report.legs) == len(res.tour.order)
    for leg in report.legs:
        assert leg.rms_m <= 5.0 and leg.max_m <= 15.0, report.summary_text()
