"""The timed hand-over on the embedded simulator: issue 14's reproductions, each a flight.

Every flight asserts the hand-over's own figure: where the aircraft was when the new mission became
active, against the plan's start. The 5 m target is a timing figure on a shared machine, measured by
benchmarks/bench_handover.py; the tests allow 15 m, which still tells the reproduced failures
(199 m, a 20 km plan) from a working hand-over."""

from __future__ import annotations

import time

import pytest
from link_support import HOME

from loiterpath.geo import WGS84

sim = pytest.importorskip("loiterpath.sim")

SENSOR = (HOME[0] + 0.012, HOME[1] + 0.006)
GUIDED = 15


def _start(speedup=20.0, listen="udpin:127.0.0.1:0", wind=(0.0, 0.0), hold_m=None):
    handle = sim.start_simulator(home=HOME, speedup=speedup, listen=listen, wind_ms=wind,
                                 airborne=(HOME[0], HOME[1], 100.0, 90.0))
    if hold_m is not None:
        with handle.lock:
            handle.vehicle.set_guided_target(HOME[0], HOME[1] + 0.002, 100.0, hold_m)
            handle.vehicle.set_mode(GUIDED)
    return handle


def _fly(link, **kw):
    from loiterpath.fly import fly_to_sensor

    opts = dict(sensor_lat=SENSOR[0], sensor_lon=SENSOR[1], radius_m=120.0, loiter_alt_m=100.0, direction="cw",
                turns=1, until="capture", check=False)
    opts.update(kw)
    return fly_to_sensor(link, **opts)


def _ok_start(res, limit_m=15.0):
    assert res.start_error is not None, res.notes
    assert res.start_error.distance_m <= limit_m, (res.start_error, res.notes)


def _circle_for(seconds_vehicle, link, speedup=20.0):
    """Let the simulated aircraft fly ``seconds_vehicle`` (reading the link so nothing queues): a
    hold is predicted on its circle once the aircraft flies it steadily."""
    t_end = time.monotonic() + seconds_vehicle / speedup
    while time.monotonic() < t_end:
        link.recv(0.05)


def test_tcp_link_left_unread_plans_from_the_fresh_state():
    """Reproduction (issue 14): a TCP link opened, then left unread (its telemetry queues), then the
    call. The queued state is discarded: the plan is as long as the geometry needs."""
    from loiterpath.link import connect

    handle = _start(listen="tcp:127.0.0.1:0")
    try:
        with connect(handle.connection_string, timeout_s=5) as link:
            time.sleep(4.0)  # 80 s of vehicle time queued
            res = _fly(link)
        _, _, d = WGS84.inv(res.state.lon_deg, res.state.lat_deg, SENSOR[1], SENSOR[0])
        assert res.plan.expected_length_m < d + 120.0 + 4 * 3.1416 * res.plan.turn_radius_m
        assert any("discarded" in n for n in res.notes)
        _ok_start(res)
        assert res.captured
    finally:
        handle.stop()


def test_an_early_upload_waits_for_its_moment():
    """Reproduction (issue 14): the switch came 0.02 s after the state where the model said 5.7 s,
    and the plan started 199 m from the aircraft. Now a moment planned far ahead is waited for."""
    from loiterpath.link import connect

    handle = _start(hold_m=150.0)
    try:
        with connect(handle.connection_string, timeout_s=5) as link:
            _circle_for(60.0, link)
            res = _fly(link, latency_s=1.0)
        assert res.switch.waited_s > 0.5
        _ok_start(res)
    finally:
        handle.stop()


def test_a_late_upload_plans_again_for_a_later_moment():
    from loiterpath.link import connect

    handle = _start(hold_m=150.0)
    try:
        with connect(handle.connection_string, timeout_s=5) as link:
            _circle_for(60.0, link)
            res = _fly(link, latency_s=0.0)  # a moment no upload can make
        assert res.replans >= 1 and any("planned again" in n for n in res.notes)
        _ok_start(res)
    finally:
        handle.stop()


def test_the_vehicles_wind_is_used_and_a_hold_in_wind_is_predicted_on_its_circle():
    from loiterpath.link import connect

    handle = _start(wind=(6.0, -3.0), hold_m=150.0)
    try:
        with connect(handle.connection_string, timeout_s=5) as link:
            _circle_for(60.0, link)
            res = _fly(link)
        assert res.wind.source == "ArduPilot WIND"
        assert res.wind.east_ms == pytest.approx(6.0, abs=1.0) and res.wind.north_ms == pytest.approx(-3.0, abs=1.0)
        assert any("ArduPilot WIND" in n for n in res.notes)
        assert res.moment.pose.how == "hold circle"
        _ok_start(res)
        assert res.captured
    finally:
        handle.stop()


def test_a_hold_in_auto_is_kept_at_its_index():
    """In AUTO on a NAV_LOITER_UNLIM hold, the new mission keeps the running items up to the hold
    (the upload changes nothing the vehicle flies) and the switch makes the next item current."""
    from loiterpath.link import connect, download, set_current, set_mode, upload
    from loiterpath.mission.items import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT, Mission, MissionItem

    handle = _start()
    try:
        with connect(handle.connection_string, timeout_s=5) as link:
            hold = (HOME[0], HOME[1] + 0.003)
            running = Mission((
                MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2]),
                MissionItem(MAV_CMD_NAV_WAYPOINT, frame=6, lat_deg=hold[0], lon_deg=hold[1] - 0.001, alt_m=100.0),
                MissionItem(MAV_CMD_NAV_LOITER_UNLIM, frame=6, param3=120.0, lat_deg=hold[0], lon_deg=hold[1],
                            alt_m=100.0),
            ), autopilot="ardupilot")
            assert upload(link, running).verified
            set_current(link, 2)
            set_mode(link, "AUTO")
            _circle_for(40.0, link)
            res = _fly(link)
            stored = download(link)
        assert any("running hold was kept at item 2" in n for n in res.notes)
        assert stored.items[2].command == MAV_CMD_NAV_LOITER_UNLIM
        assert len(stored.items) == len(res.plan.mission.items)
        _ok_start(res)
        assert res.captured
    finally:
        handle.stop()
