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


def test_fly_tour_from_a_hold_on_the_simulator(tmp_path):
    from loiterpath import sim
    from loiterpath.fly_tour import fly_tour
    from loiterpath.link import connect

    handle = sim.start_simulator(home=HOME, speedup=20.0, airborne=(HOME[0], HOME[1], 100.0, 90.0))
    try:
        with handle.lock:
            handle.vehicle.set_guided_target(HOME[0], HOME[1] + 0.002, 100.0, 120.0)
            handle.vehicle.set_mode(15)
        with connect(handle.connection_string, timeout_s=5) as link:
            t_end = time.monotonic() + 2.0  # 40 s of vehicle time: settled on the hold
            while time.monotonic() < t_end:
                link.recv(0.05)
            res = fly_tour(link, sensors=SENSORS, record_tlog=tmp_path / "tour.tlog")
    finally:
        handle.stop()
    assert res.upload.verified and res.completed
    assert res.tour.proven and len(res.tour.order) == len(SENSORS)
    assert res.start_error is not None and res.start_error.distance_m <= 15.0  # 5 m: bench_handover.py
    assert res.report is not None and res.report.passed, res.report.summary_text()
    assert [v.sensor - 1 for v in res.report.visits] == list(res.tour.order)
    assert res.track_path.exists()


def test_fly_tour_refuses_unknown_options():
    from loiterpath.errors import InputError
    from loiterpath.fly_tour import fly_tour

    with pytest.raises(InputError, match="bogus"):
        fly_tour(object(), sensors=SENSORS, bogus=1)
