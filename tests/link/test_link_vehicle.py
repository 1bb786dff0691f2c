"""Vehicle control, parameters and telemetry against the loopback protocol peer."""

from __future__ import annotations

import math

import pytest
from pymavlink import mavutil

from loiterpath.link import ArmingRefused, CommandRejected, Timeout
from loiterpath.link.telemetry import TlogRecorder, samples, wait_sample
from loiterpath.link.vehicle import (arm, disarm, mode_name, px4_custom_mode, read_flight_params,
                                     read_params, request_message_interval, request_telemetry, set_mode)


def test_arm_and_disarm(linked):
    peer, link = linked()
    arm(link)
    assert peer.armed and link.armed
    disarm(link)
    assert not peer.armed and link.armed is False


def test_arm_refused_names_reason(linked):
    peer, link = linked(arm_refuse="PreArm: Throttle not zero")
    with pytest.raises(ArmingRefused) as ei:
        arm(link)
    msg = str(ei.value)
    assert "MAV_RESULT_FAILED" in msg and "PreArm: Throttle not zero" in msg


def test_armed_vehicle_refuses_disarm(linked):
    peer, link = linked(armed=True, disarm_refuse=True)
    with pytest.raises(ArmingRefused, match="TEMPORARILY_REJECTED"):
        disarm(link)
    assert peer.armed


def test_command_unanswered_times_out(linked):
    peer, link = linked(ignore_commands=frozenset({400}))
    with pytest.raises(Timeout, match="COMMAND_ACK"):
        arm(link, timeout_s=0.2, retries=1)


@pytest.mark.parametrize("name,number", [("AUTO", 10), ("GUIDED", 15), ("LOITER", 12), ("RTL", 11),
                                         ("TAKEOFF", 13)])
def test_arduplane_modes(linked, name, number):
    peer, link = linked(mode=0)
    set_mode(link, name)
    assert peer.mode == number and link.custom_mode == number
    assert mode_name("ardupilot", number) == name


def test_px4_modes(linked):
    peer, link = linked(autopilot="px4", mode=px4_custom_mode(3))
    set_mode(link, "AUTO")
    assert peer.mode == px4_custom_mode(4, 4)
    assert mode_name("px4", link.custom_mode) == "AUTO.MISSION"
    set_mode(link, "LOITER")
    assert peer.mode == px4_custom_mode(4, 3)
    cmd = peer.stats["commands"][-1]
    assert cmd[0] == 176 and cmd[2] == 4 and cmd[3] == 3


def test_unknown_mode_is_input_error(linked):
    from loiterpath.errors import InputError
    _, link = linked()
    with pytest.raises(InputError):
        set_mode(link, "WARP")


def test_mode_refused(linked):
    _, link = linked()
    with pytest.raises(CommandRejected, match="DENIED"):
        set_mode(link, 99)


def test_message_interval(linked):
    peer, link = linked()
    request_message_interval(link, "GLOBAL_POSITION_INT", 4.0)
    assert peer.stats["intervals"][mavutil.mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT] == pytest.approx(250000)
    request_message_interval(link, 74, 0)
    assert peer.stats["intervals"][74] == -1
    assert request_telemetry(link, 10.0) == []


def test_read_params_new_names(linked):
    _, link = linked()
    fp = read_flight_params(link, timeout_s=0.2, retries=1)
    assert fp.roll_limit_deg == 65.0 and fp.airspeed_cruise_ms == 22.0
    assert fp.loiter_radius_m == 80.0 and fp.l1_period_s == 15.0 and fp.l1_damping == 0.75
    assert dict(fp.sources)["roll_limit_deg"] == "ROLL_LIMIT_DEG"


def test_read_params_legacy_names(linked):
    _, link = linked(params={"LIM_ROLL_CD": 4500.0, "TRIM_ARSPD_CM": 1200.0, "WP_LOITER_RAD": -60.0,
                             "NAVL1_PERIOD": 17.0})
    fp = read_flight_params(link, timeout_s=0.2, retries=1)
    assert fp.roll_limit_deg == pytest.approx(45.0) and fp.airspeed_cruise_ms == pytest.approx(12.0)
    assert fp.loiter_radius_m == -60.0 and fp.l1_damping is None
    assert dict(fp.sources)["airspeed_cruise_ms"] == "TRIM_ARSPD_CM"


def test_read_params_with_loss(linked):
    _, link = linked(drop=0.3, seed=5)
    got = read_params(link, ["ROLL_LIMIT_DEG", "NAVL1_PERIOD", "WP_RADIUS"], timeout_s=0.2, retries=8)
    assert got == {"ROLL_LIMIT_DEG": 65.0, "NAVL1_PERIOD": 15.0, "WP_RADIUS": 50.0}


def test_telemetry_samples(linked):
    peer, link = linked(heading_deg=90.0, speed_ms=20.0, mode=12)
    s = wait_sample(link)
    assert s.lat_deg == pytest.approx(peer.cfg.start[0], abs=1e-3)
    assert s.heading_deg == pytest.approx(90.0, abs=1.0)
    got = []
    for s in samples(link, duration_s=5.0):
        got.append(s)
        if len(got) >= 5 and not math.isnan(s.airspeed_ms) and s.mission_seq is not None:
            break
    last = got[-1]
    assert last.groundspeed_ms == pytest.approx(20.0, abs=0.2)
    assert last.ve_ms == pytest.approx(20.0, abs=0.2) and abs(last.vn_ms) < 0.2
    assert last.mode == "LOITER" and last.armed is False
    assert last.airspeed_ms == pytest.approx(20.0)
    assert last.alt_rel_m == pytest.approx(100.0, abs=0.01)
    assert last.alt_amsl_m == pytest.approx(684.0, abs=0.01)


def test_tlog_recorder_readable_by_pymavlink(linked, tmp_path):
    peer, link = linked()
    path = tmp_path / "flight.tlog"
    with TlogRecorder(link, path) as rec:
        n = 0
        for _ in samples(link, duration_s=5.0):
            n += 1
            if n >= 5:
                break
        assert not path.exists()  # only moved into place when closed
    assert path.exists() and rec.count > 0
    log = mavutil.mavlink_connection(str(path))
    types = set()
    positions = 0
    while True:
        m = log.recv_match()
        if m is None:
            break
        types.add(m.get_type())
        positions += m.get_type() == "GLOBAL_POSITION_INT"
        assert m._timestamp > 1.6e9
    assert positions >= 5 and "HEARTBEAT" in types
