"""Heartbeat, commands with COMMAND_ACK, parameters and telemetry streams counted in sim time."""

from __future__ import annotations

import time

import pytest
from _server_support import command, connect, drain, start_stub, wait_for
from pymavlink import mavutil

MAVLINK = mavutil.mavlink


@pytest.fixture
def sim():
    with start_stub(speedup=50.0) as handle:
        yield handle


def test_heartbeat_is_an_arduplane(sim):
    m = connect(sim.connection_string)
    try:
        hb = wait_for(m, "HEARTBEAT")
        assert hb.type == MAVLINK.MAV_TYPE_FIXED_WING and hb.autopilot == MAVLINK.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert hb.base_mode & MAVLINK.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert not hb.base_mode & MAVLINK.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == 0
        assert m.mavlink20()
        assert command(m, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == MAVLINK.MAV_RESULT_ACCEPTED
        hb = wait_for(m, "HEARTBEAT", lambda h: h.base_mode & MAVLINK.MAV_MODE_FLAG_SAFETY_ARMED)
        assert hb is not None and hb.system_status == MAVLINK.MAV_STATE_ACTIVE
        assert command(m, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == MAVLINK.MAV_RESULT_ACCEPTED
        assert command(m, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 7).result == MAVLINK.MAV_RESULT_UNSUPPORTED
    finally:
        m.close()


def test_arm_refusal_has_statustext():
    with start_stub(params={"ARMING_REFUSE": 1.0}) as sim:
        m = connect(sim.connection_string)
        try:
            m.mav.command_long_send(m.target_system, m.target_component, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                    1, 0, 0, 0, 0, 0, 0)
            got = {}
            deadline = time.monotonic() + 20
            while len(got) < 2 and time.monotonic() < deadline:
                msg = m.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=0.25)
                if msg is not None:
                    got[msg.get_type()] = msg
            assert got["COMMAND_ACK"].result == MAVLINK.MAV_RESULT_FAILED
            assert "PreArm" in got["STATUSTEXT"].text
        finally:
            m.close()


def test_mode_changes(sim):
    m = connect(sim.connection_string)
    try:
        ack = command(m, MAVLINK.MAV_CMD_DO_SET_MODE, MAVLINK.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 15)
        assert ack.result == MAVLINK.MAV_RESULT_ACCEPTED
        assert wait_for(m, "HEARTBEAT", lambda h: h.custom_mode == 15) is not None
        m.mav.set_mode_send(m.target_system, MAVLINK.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 11)
        assert wait_for(m, "HEARTBEAT", lambda h: h.custom_mode == 11) is not None   # no ACK (as ArduPlane 4.7)
        m.mav.command_long_send(m.target_system, m.target_component, MAVLINK.MAV_CMD_DO_SET_MODE, 0,
                                MAVLINK.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 99, 0, 0, 0, 0, 0)
        assert wait_for(m, "STATUSTEXT", lambda t: t.text == "No such mode 99") is not None   # then the ACK
        ack = wait_for(m, "COMMAND_ACK", lambda a: a.command == MAVLINK.MAV_CMD_DO_SET_MODE)
        assert ack.result == MAVLINK.MAV_RESULT_FAILED
        ack = command(m, MAVLINK.MAV_CMD_DO_SET_MODE, 0, 10)
        assert ack.result == MAVLINK.MAV_RESULT_DENIED                 # only custom modes
        ack = command(m, MAVLINK.MAV_CMD_DO_SET_MODE, MAVLINK.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, float("nan"))
        assert ack.result == MAVLINK.MAV_RESULT_UNSUPPORTED
        m.set_mode(10)                                   # pymavlink's own helper
        assert wait_for(m, "HEARTBEAT", lambda h: h.custom_mode == 10) is not None
        assert command(m, 31000).result == MAVLINK.MAV_RESULT_UNSUPPORTED
    finally:
        m.close()


def test_command_int_and_guided_target(sim):
    m = connect(sim.connection_string)
    try:
        m.mav.command_int_send(m.target_system, m.target_component, MAVLINK.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                               MAVLINK.MAV_CMD_DO_REPOSITION, 0, 0, -1, MAVLINK.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE,
                               120.0, 0, 474100000, 85600000, 150.0)
        ack = wait_for(m, "COMMAND_ACK", lambda a: a.command == MAVLINK.MAV_CMD_DO_REPOSITION)
        assert ack.result == MAVLINK.MAV_RESULT_ACCEPTED
        with sim.lock:
            assert sim.vehicle.mode == 15
            assert sim.vehicle.guided == pytest.approx((47.41, 8.56, 150.0, 120.0))
        m.mav.command_int_send(m.target_system, m.target_component, 0, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0,
                               1, 0, 0, 0, 0, 0, 0)
        assert wait_for(m, "COMMAND_ACK", lambda a: a.command == 400).result == 0
    finally:
        m.close()


def test_params_read_list_set(sim):
    m = connect(sim.connection_string)
    try:
        m.mav.param_request_read_send(m.target_system, m.target_component, b"WP_LOITER_RAD", -1)
        pv = wait_for(m, "PARAM_VALUE", lambda p: p.param_id == "WP_LOITER_RAD")
        assert pv.param_value == 80.0
        n = pv.param_count
        m.mav.param_request_read_send(m.target_system, m.target_component, b"", 0)
        assert wait_for(m, "PARAM_VALUE", lambda p: p.param_index == 0) is not None
        m.param_set_send("WP_LOITER_RAD", 120.0)
        pv = wait_for(m, "PARAM_VALUE", lambda p: p.param_id == "WP_LOITER_RAD")
        assert pv.param_value == 120.0
        with sim.lock:
            assert sim.vehicle.params["WP_LOITER_RAD"] == 120.0
        # ArduPlane ignores a NaN value and an unknown name without a word (measured): so does the simulator
        m.param_set_send("WP_LOITER_RAD", float("nan"))
        m.param_set_send("NO_SUCH_PARAM", 1.0)
        assert wait_for(m, "PARAM_VALUE", lambda p: p.param_id in ("WP_LOITER_RAD", "NO_SUCH_PARAM"),
                        timeout_s=1.0) is None
        with sim.lock:
            assert sim.vehicle.params["WP_LOITER_RAD"] == 120.0 and "NO_SUCH_PARAM" not in sim.vehicle.params
        drain(m)
        m.param_fetch_all()
        seen = {}
        deadline = time.monotonic() + 20
        while len(seen) < n and time.monotonic() < deadline:
            p = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.25)
            if p is not None:
                seen[p.param_index] = (p.param_id, p.param_value)
        assert sorted(seen) == list(range(n))
        assert dict(seen.values())["NAVL1_PERIOD"] == 15.0
    finally:
        m.close()


def _count_in_sim_window(m, msg_types, window_s):
    """Count each of ``msg_types`` over ``window_s`` SIM seconds, using SYSTEM_TIME (streamed at
    ~1 Hz by default) and time-stamped messages as the clock: counting starts at the first stamp seen
    and stops at the first stamp ``window_s`` later (messages stamped at or after the end excluded)."""
    counts = {t: 0 for t in msg_types}
    first = None
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        msg = m.recv_match(type=list(msg_types) + ["SYSTEM_TIME"], blocking=True, timeout=0.25)
        if msg is None:
            continue
        stamp = getattr(msg, "time_boot_ms", None)
        if stamp is not None:
            t = stamp / 1000.0
            if first is None:
                first = t
            if t - first >= window_s - 1e-9:
                break
        if first is not None and msg.get_type() in counts:
            counts[msg.get_type()] += 1
    return counts


def test_streams_at_requested_rate_in_sim_time(sim):
    m = connect(sim.connection_string)
    try:
        ack = command(m, MAVLINK.MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 100_000)
        assert ack.result == MAVLINK.MAV_RESULT_ACCEPTED
        ack = command(m, MAVLINK.MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK.MAVLINK_MSG_ID_ATTITUDE, 250_000)
        assert ack.result == MAVLINK.MAV_RESULT_ACCEPTED
        drain(m)
        c = _count_in_sim_window(m, ["GLOBAL_POSITION_INT", "ATTITUDE", "VFR_HUD", "HEARTBEAT"], 10.0)
        assert 99 <= c["GLOBAL_POSITION_INT"] <= 101    # 10 Hz over 10 sim seconds
        assert 39 <= c["ATTITUDE"] <= 41                # 4 Hz
        assert 9 <= c["VFR_HUD"] <= 11                  # untouched: the ~1 Hz default
        assert 9 <= c["HEARTBEAT"] <= 11                # 1 Hz
        ack = command(m, MAVLINK.MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK.MAVLINK_MSG_ID_VFR_HUD, -1)
        assert ack.result == MAVLINK.MAV_RESULT_ACCEPTED
        drain(m)
        c = _count_in_sim_window(m, ["GLOBAL_POSITION_INT", "VFR_HUD"], 3.0)
        assert c["VFR_HUD"] == 0 and c["GLOBAL_POSITION_INT"] >= 29
        ack = command(m, MAVLINK.MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 0)
        assert ack.result == MAVLINK.MAV_RESULT_ACCEPTED                # 0 = back to the default
        drain(m)
        c = _count_in_sim_window(m, ["GLOBAL_POSITION_INT"], 5.0)
        assert 4 <= c["GLOBAL_POSITION_INT"] <= 6
    finally:
        m.close()


def test_streams_are_per_link(sim):
    a = connect(sim.connection_string, sysid=250)
    b = connect(sim.connection_string, sysid=251)
    try:
        assert command(a, MAVLINK.MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                       50_000).result == 0
        drain(b)
        assert 49 <= _count_in_sim_window(a, ["GLOBAL_POSITION_INT"], 2.5)["GLOBAL_POSITION_INT"] <= 51
        assert 2 <= _count_in_sim_window(b, ["GLOBAL_POSITION_INT"], 2.5)["GLOBAL_POSITION_INT"] <= 3
    finally:
        a.close()
        b.close()


def test_interval_refusals_and_request_message(sim):
    m = connect(sim.connection_string)
    try:
        ack = command(m, MAVLINK.MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK.MAVLINK_MSG_ID_ATTITUDE, 100_000, 1)
        assert ack.result == MAVLINK.MAV_RESULT_DENIED                 # param3 (response target) must be 0
        ack = command(m, MAVLINK.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100_000)
        assert ack.result == MAVLINK.MAV_RESULT_DENIED                 # ArduPlane: DENIED for what it cannot send
        ack = command(m, MAVLINK.MAV_CMD_REQUEST_MESSAGE, MAVLINK.MAVLINK_MSG_ID_HOME_POSITION)
        assert ack.result == MAVLINK.MAV_RESULT_ACCEPTED
        home = wait_for(m, "HOME_POSITION")
        assert home.latitude == 473977420 and home.altitude == 488000
        assert command(m, MAVLINK.MAV_CMD_REQUEST_MESSAGE, 4242).result == MAVLINK.MAV_RESULT_FAILED
        assert command(m, MAVLINK.MAV_CMD_REQUEST_MESSAGE, MAVLINK.MAVLINK_MSG_ID_AUTOPILOT_VERSION).result == 0
        av = wait_for(m, "AUTOPILOT_VERSION")
        assert av.capabilities & MAVLINK.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    finally:
        m.close()


def test_telemetry_timestamps_are_sim_time(sim):
    m = connect(sim.connection_string)
    try:
        st = wait_for(m, "SYSTEM_TIME")
        with sim.lock:
            now_ms = sim.sim_time_s * 1000.0
        assert 0 < st.time_boot_ms <= now_ms
        gps = wait_for(m, "GPS_RAW_INT")
        assert gps.fix_type >= 3 and gps.lat == pytest.approx(473977420, abs=10_000)
        with sim.lock:
            sim.vehicle.set_mode(5)          # ArduPlane sends no NAV_CONTROLLER_OUTPUT in MANUAL
        nav = wait_for(m, "NAV_CONTROLLER_OUTPUT")
        assert nav.wp_dist == 100
        sys_status = wait_for(m, "SYS_STATUS")
        assert sys_status.voltage_battery > 0
    finally:
        m.close()


def test_guided_mission_item_current_2(sim):
    m = connect(sim.connection_string)
    try:
        it = mavutil.mavlink.MAVLink_mission_item_int_message(1, 1, 0, 6, 16, 2, 1, 0, 0, 0, 0, 474000000,
                                                              85500000, 90.0, 0)
        m.mav.send(it)
        assert wait_for(m, "MISSION_ACK").type == MAVLINK.MAV_MISSION_ERROR          # not in GUIDED
        assert command(m, MAVLINK.MAV_CMD_DO_SET_MODE, 1, 15).result == 0
        m.mav.send(it)
        assert wait_for(m, "MISSION_ACK").type == MAVLINK.MAV_MISSION_ACCEPTED
        with sim.lock:
            assert sim.vehicle.guided == pytest.approx((47.4, 8.55, 90.0, None))
            assert sim.vehicle.mission[1:] == []       # not stored in the mission
    finally:
        m.close()
