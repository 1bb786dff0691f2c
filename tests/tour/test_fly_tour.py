"""`fly_tour`: a tour handed over to an aircraft in flight (the simulator, holding in GUIDED), planned
for the hand-over moment, flown and checked visit by visit (issue 16: "let fly take it")."""

from __future__ import annotations

import time

import pytest

from loiterpath.geo import LocalFrame
from loiterpath.mission.tour_plan import Sensor

HOME = (-35.363262, 149.165237, 584.0)
FRAME = LocalFrame(HOME[0], HOME[1])


def _ll(e, n):
    lat, lon = FRAME.to_geodetic(e, n)
    return float(lat), float(lon)


SENSORS = [Sensor(*_ll(900.0, 700.0), 150.0, 1, "either", 100.0),
           Sensor(*_ll(1300.0, 1500.0), 120.0, 0, "cw", 100.0),
           Sensor(*_ll(300.0, 1600.0), 140.0, 1, "either", 100.0),
           Sensor(*_ll(-300.0, 900.0), 150.0, 0, "ccw", 100.0)]


def _settle(handle, link, vehicle_s: float) -> None:
    """Read the link (or sleep, without one) until ``vehicle_s`` of vehicle time have passed: settled on the hold. Counted in
    vehicle time: on a loaded machine 2 s of wall time were not 40 s at speed-up 20, the aircraft was
    still converging onto the hold, the flow predicted along a circle it did not fly (140 m start)."""
    with handle.lock:
        t_end = handle.vehicle.time_s + vehicle_s
    while True:
        if link is None:
            time.sleep(0.1)
        else:
            link.recv(0.05)
        with handle.lock:
            if handle.vehicle.time_s >= t_end:
                return


def test_fly_tour_from_a_hold_on_the_simulator(tmp_path):
    from loiterpath import sim
    from loiterpath.fly_tour import fly_tour
    from loiterpath.link import connect

    # speed-up 8, as the e2e flights: at 20 a 65 ms stall of a loaded CI worker is 30 m of start
    handle = sim.start_simulator(home=HOME, speedup=8.0, airborne=(HOME[0], HOME[1], 100.0, 90.0))
    try:
        with handle.lock:
            handle.vehicle.set_guided_target(HOME[0], HOME[1] + 0.002, 100.0, 120.0)
            handle.vehicle.set_mode(15)
        with connect(handle.connection_string, timeout_s=5) as link:
            _settle(handle, link, 40.0)
            res = fly_tour(link, sensors=SENSORS, record_tlog=tmp_path / "tour.tlog")
    finally:
        handle.stop()
    assert res.upload.verified and res.completed
    assert len(res.tour.order) == len(SENSORS)
    assert res.tour.extra["model_length_m"] <= res.tour.length_m  # the flyable legs cost a little more
    assert res.start_error is not None and res.start_error.distance_m <= 15.0  # 5 m: bench_handover.py
    # every visit and leg within the checker's limits (legs made flyable: docs/tour.md 5b)
    assert res.report is not None and len(res.report.visits) == len(res.tour.order)
    assert res.report.passed, res.report.summary_text()
    assert res.track_path.exists()


def test_fly_tour_refuses_unknown_options():
    from loiterpath.errors import InputError
    from loiterpath.fly_tour import fly_tour

    with pytest.raises(InputError, match="bogus"):
        fly_tour(object(), sensors=SENSORS, bogus=1)


def test_cli_fly_sensors_flies_a_tour(tmp_path, capsys):
    from loiterpath import sim
    from loiterpath.cli import main

    csv = tmp_path / "sensors.csv"
    csv.write_text("lat,lon,radius_m,turns,direction\n" + "".join(
        f"{s.lat:.7f},{s.lon:.7f},{s.radius_m:g},1,{s.direction}\n" for s in (SENSORS[0], SENSORS[3])))
    handle = sim.start_simulator(home=HOME, speedup=8.0, airborne=(HOME[0], HOME[1], 100.0, 90.0))
    try:
        with handle.lock:
            handle.vehicle.set_guided_target(HOME[0], HOME[1] + 0.002, 100.0, 120.0)
            handle.vehicle.set_mode(15)
        _settle(handle, None, 40.0)
        rc = main(["fly", "--connect", handle.connection_string, "--sensors", str(csv), "--out", str(tmp_path / "o"),
                   "--quiet"])
    finally:
        handle.stop()
    out = capsys.readouterr().out
    # the hand-over, the command's outputs and the flight's verdict; check agrees with fly's
    assert rc == 0, out
    assert "tour: 2 sensors" in out and "tour completed" in out and "upload verified" in out
    start = float(out.split("start: ")[1].split(" m")[0])
    assert start <= 15.0, out
    for name in ("tour.json", "mission.waypoints", "mission.plan", "track.tlog", "report.json"):
        assert (tmp_path / "o" / name).exists(), name
    assert main(["check", "--plan", str(tmp_path / "o" / "tour.json"), "--track", str(tmp_path / "o" / "track.tlog"),
                 "--quiet"]) == rc


def test_three_sensor_tour_flies_every_leg_offline():
    # was 33 m RMS / 104 m max on leg 2: sensor 2's 0-turn visit is left where it is reached, and
    # its loiter item made the aircraft bank onto the circle and back, then loop the next arc
    from loiterpath.check import Track
    from loiterpath.check.tour import check_tour
    from loiterpath.mission.tour_plan import make_tour_plan
    from loiterpath.sim.vehicle import SimVehicle

    tour = make_tour_plan(start_lat=HOME[0], start_lon=HOME[1] + 0.0035, start_alt_m=100.0, heading_deg=180.0,
                          sensors=SENSORS[:3], airspeed_ms=22.0, bank_limit_deg=65.0, home=HOME)
    v = SimVehicle(*HOME, airborne=tour.start)
    v.load_mission(list(tour.mission.items))
    v.set_mode(10)
    report = check_tour(tour, Track.from_states(v.run(tour.time_s * 1.2 + 120.0, 0.2), source="sim"))
    assert report.passed, report.summary_text()


def test_a_zero_turn_visit_left_where_it_is_reached_is_a_point_of_one_path():
    from loiterpath.mission.tour_encode import touch_and_go
    from loiterpath.mission.tour_plan import make_tour_plan

    tour = make_tour_plan(start_lat=HOME[0], start_lon=HOME[1] + 0.0035, start_alt_m=100.0, heading_deg=180.0,
                          sensors=SENSORS[:3], airspeed_ms=22.0, bank_limit_deg=65.0, home=HOME)
    k = tour.order.index(1)  # sensor 2: 0 turns
    assert tour.arrival_rad[k] == pytest.approx(tour.departure_rad[k], abs=1e-9)
    assert touch_and_go({"turns": 0, "arrival": tour.arrival_rad[k], "departure": tour.departure_rad[k]})
    s2 = SENSORS[1]
    at_s2 = [it for it in tour.mission.items if abs(it.lat_deg - s2.lat) < 1e-7 and abs(it.lon_deg - s2.lon) < 1e-7]
    assert at_s2 == []
    assert tour.roles.count("target-loiter") == 2
    # leg 1's last arc and leg 2's first turn round one circle: one arc item for both
    ends = (tour.legs[k].segments[-1].kind, tour.legs[k + 1].segments[0].kind)
    assert ends[0] == ends[1]
