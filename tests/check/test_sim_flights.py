"""Tracks recorded from the embedded simulator: planned flights pass the check, broken ones fail it."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import pytest

from loiterpath.check import Track, check_track, read_track
from loiterpath.errors import InputError
from loiterpath.geo import LocalFrame

sim_vehicle = pytest.importorskip("loiterpath.sim.vehicle")
planner = pytest.importorskip("loiterpath.mission.planner")

HOME = (-35.363262, 149.165237, 584.0)
FRAME = LocalFrame(HOME[0], HOME[1])
AUTO = 10
ROUTES = [  # sensor east, north of the start (m), start compass heading (deg), circle radius (m)
    (800.0, 1500.0, 0.0, 150.0),
    (-1200.0, 300.0, 90.0, 120.0),
    (300.0, -900.0, 270.0, 200.0),
]


def _plan(sx, sy, hdg, radius, direction="either"):
    slat, slon = FRAME.to_geodetic(0.0, 0.0)
    glat, glon = FRAME.to_geodetic(sx, sy)
    return planner.make_plan(start_lat=float(slat), start_lon=float(slon), start_alt_m=100.0, heading_deg=hdg,
                             sensor_lat=float(glat), sensor_lon=float(glon), radius_m=radius, loiter_alt_m=100.0,
                             airspeed_ms=22.0, bank_limit_deg=45.0, home=HOME, turns=2, direction=direction)


def _vehicle(plan, mission=None):
    v = sim_vehicle.SimVehicle(*HOME, airborne=(plan.start_lat, plan.start_lon, plan.start_alt_m,
                                                plan.start_heading_deg))
    v.load_mission(list((mission or plan.mission).items))
    v.set_mode(AUTO)
    return v


def _at_sensor(plan, item) -> bool:
    """A loiter item on the target circle (not one of the arcs of the route)."""
    x, y = LocalFrame(plan.origin_lat, plan.origin_lon).to_local(item.lat_deg, item.lon_deg)
    return item.command in (17, 18, 19) and math.hypot(x, y) < 1.0


def _duration(plan):
    return plan.expected_time_s * 1.5 + 2.5 * 2 * math.pi * plan.circle_radius_m / plan.groundspeed_ms


def _fly(v, until_s, dt=0.1) -> Track:
    return Track.from_states(v.run(until_s, dt), source="embedded simulator")


@pytest.mark.parametrize("route", ROUTES)
def test_planned_flight_passes(route):
    plan = _plan(*route)
    rep = check_track(plan, _fly(_vehicle(plan), _duration(plan)))
    assert rep.passed, rep.summary_text()
    lo = rep.metrics.loiter
    assert lo.direction == plan.direction
    assert abs(lo.radius_error_m) < 0.05 * plan.circle_radius_m
    # the reference: a stable loiter within 1.1-1.5 x (up to 2 x) the ideal time
    assert 0.8 < lo.time_ratio < 2.0


def test_loiter_flown_the_wrong_way_fails():
    plan = _plan(*ROUTES[0])
    items = list(plan.mission.items)
    flipped = [replace(it, param3=-it.param3) if _at_sensor(plan, it) else it for it in items]
    mission = replace(plan.mission, items=tuple(flipped))
    rep = check_track(plan, _fly(_vehicle(plan, mission), _duration(plan)))
    assert not rep.passed
    assert rep.verdict("direction").status == "fail"
    assert rep.metrics.loiter.direction != plan.direction


def test_loiter_model_mismatch_shows_in_the_radius():
    # command the radius the plan wants to *fly* (ignoring the loiter model): ArduPlane flies wider
    plan = _plan(*ROUTES[1])
    items = list(plan.mission.items)
    naive = [replace(it, param3=math.copysign(round(plan.circle_radius_m), it.param3))
             if _at_sensor(plan, it) else it for it in items]
    rep = check_track(plan, _fly(_vehicle(plan, replace(plan.mission, items=tuple(naive))), _duration(plan)))
    lo = rep.metrics.loiter
    assert lo.radius_mean_m is not None and lo.radius_mean_m > plan.circle_radius_m + 5.0


@pytest.mark.slow
def test_flight_recorded_over_mavlink_passes(tmp_path):
    """The whole loop: mission uploaded over MAVLink, flown in AUTO, telemetry recorded to a .tlog,
    read back and checked. A low speed-up keeps the straight flight before AUTO short (the vehicle
    starts airborne at the plan's start pose and flies on while the mission uploads)."""
    sim = pytest.importorskip("loiterpath.sim")
    link_mod = pytest.importorskip("loiterpath.link")
    from loiterpath.link.telemetry import TlogRecorder
    from loiterpath.link.vehicle import request_telemetry, set_mode

    plan = _plan(*ROUTES[2])
    path = tmp_path / "flight.tlog"
    until = plan.expected_time_s * 1.3 + 1.5 * 2 * math.pi * plan.circle_radius_m / plan.groundspeed_ms
    with sim.start_simulator(home=HOME, speedup=6.0, airborne=(plan.start_lat, plan.start_lon, plan.start_alt_m,
                                                               plan.start_heading_deg)) as handle:
        link = link_mod.connect(handle.connection_string, timeout_s=10.0)
        try:
            with TlogRecorder(link, path):
                link_mod.upload(link, plan.mission)
                set_mode(link, "AUTO")
                request_telemetry(link, 10.0)
                deadline = time.monotonic() + until / 6.0 + 30.0
                while handle.sim_time_s < until and time.monotonic() < deadline:
                    link.recv(0.2)
        finally:
            link.close()
    track = read_track(path)
    rep = check_track(plan, track)
    assert len(track) > 200
    assert rep.passed, rep.summary_text()
    assert rep.metrics.loiter.direction == plan.direction


def test_calibrate_on_simulated_loiters_matches_the_reference():
    """Loiters at 80 m and 120 m commanded on the simulator; the fitted model reproduces the SITL
    figures of the reference (96.5 m and 136 m flown at 684 m AMSL, about 116 m for 100 m)."""
    from loiterpath.check.calibrate import LoiterTarget, calibrate
    from loiterpath.mission.items import (MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM,
                                          MAV_CMD_NAV_WAYPOINT, MissionItem)

    centre = (HOME[0] + 0.005, HOME[1])
    items = [MissionItem(MAV_CMD_NAV_WAYPOINT, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=0.0),
             MissionItem(MAV_CMD_NAV_LOITER_TURNS, param1=4, param3=80.0, lat_deg=centre[0], lon_deg=centre[1],
                         alt_m=100.0),
             MissionItem(MAV_CMD_NAV_LOITER_TURNS, param1=4, param3=120.0, lat_deg=centre[0], lon_deg=centre[1],
                         alt_m=100.0),
             MissionItem(MAV_CMD_NAV_LOITER_UNLIM, param3=120.0, lat_deg=centre[0], lon_deg=centre[1], alt_m=100.0)]
    v = sim_vehicle.SimVehicle(*HOME, airborne=(HOME[0], HOME[1], 100.0, 0.0))
    v.load_mission(items)
    v.set_mode(AUTO)
    cal = calibrate([_fly(v, 300.0)], [LoiterTarget(centre[0], centre[1], (80.0, 120.0), "test")])
    flown = {s.commanded_m: s.flown_m for s in cal.samples}
    assert flown[80.0] == pytest.approx(96.5, abs=2.0)
    assert flown[120.0] == pytest.approx(136.0, abs=2.0)
    assert cal.model.flown_radius(100.0, HOME[2] + 100.0) == pytest.approx(116.0, abs=2.0)
    assert all(s.direction == "cw" for s in cal.samples)


@pytest.mark.slow
def test_live_calibration_on_the_simulator(tmp_path, capsys):
    """``loiterpath calibrate --connect``: the simulator flies loiters at 80 m and 120 m commanded
    (its mission uploaded first over MAVLink); the command downloads the mission, records and fits."""
    sim = pytest.importorskip("loiterpath.sim")
    link_mod = pytest.importorskip("loiterpath.link")
    from loiterpath.cli import main
    from loiterpath.link.vehicle import set_mode
    from loiterpath.mission.items import (MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM,
                                          MAV_CMD_NAV_WAYPOINT, Mission, MissionItem)
    from loiterpath.mission.loiter_model import LoiterModel

    centre = (HOME[0] + 0.004, HOME[1])
    mission = Mission((
        MissionItem(MAV_CMD_NAV_WAYPOINT, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=0.0),
        MissionItem(MAV_CMD_NAV_LOITER_TURNS, param1=4, param3=-80.0, lat_deg=centre[0], lon_deg=centre[1],
                    alt_m=100.0),
        MissionItem(MAV_CMD_NAV_LOITER_TURNS, param1=4, param3=-120.0, lat_deg=centre[0], lon_deg=centre[1],
                    alt_m=100.0),
        MissionItem(MAV_CMD_NAV_LOITER_UNLIM, param3=-120.0, lat_deg=centre[0], lon_deg=centre[1], alt_m=100.0),
    ))
    out, tlog = tmp_path / "model.json", tmp_path / "live.tlog"
    with sim.start_simulator(home=HOME, speedup=25.0, airborne=(HOME[0], HOME[1], 100.0, 0.0)) as handle:
        link = link_mod.connect(handle.connection_string, timeout_s=10.0)
        try:
            link_mod.upload(link, mission)
            set_mode(link, "AUTO")
        finally:
            link.close()
        code = main(["calibrate", "--connect", handle.connection_string, "--duration", "14",
                     "--save-tlog", str(tlog), "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    model = LoiterModel.load(out)
    assert model.flown_radius(100.0, HOME[2] + 100.0) == pytest.approx(116.0, abs=2.5)
    assert "commanded 80 m" in text and "commanded 120 m" in text and "(ccw" in text
    assert len(read_track(tlog)) > 100


def test_track_from_vehicle_states():
    v = sim_vehicle.SimVehicle(*HOME, airborne=(HOME[0], HOME[1], 100.0, 90.0))
    states = v.run(3.0, 0.5)
    assert [round(s.time_s, 6) for s in states] == [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    tr = Track.from_states(states, source="unit")
    assert len(tr) == 6 and tr.source == "unit"
    assert tr.heading_deg[0] == pytest.approx(90.0, abs=1.0)  # course of the ground velocity
    assert tr.alt_m[-1] == pytest.approx(states[-1].rel_alt_m)
    with pytest.raises(InputError, match="no vehicle states"):
        Track.from_states([])
