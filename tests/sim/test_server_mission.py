"""The simulator's mission protocol against pymavlink clients, including pymavlink's own mission tools."""

from __future__ import annotations

import math
import time

import pytest
from _server_support import HOME, command, connect, download, drain, item_int, start_stub, upload, wait_for
from pymavlink import mavutil, mavwp

MAVLINK = mavutil.mavlink
LAT, LON = 47.40, 8.55

QGC_WPL = """QGC WPL 110
0\t1\t0\t16\t0.000000\t0.000000\t0.000000\t0.000000\t1.000000\t2.000000\t3.000000\t1
1\t0\t3\t22\t15.000000\t0.000000\t0.000000\t0.000000\t47.400000\t8.550000\t100.000000\t1
2\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t47.405000\t8.552000\t100.000000\t1
3\t0\t3\t18\t3.600000\t0.000000\t-312.000000\t1.000000\t47.410000\t8.555000\t120.000000\t1
4\t0\t3\t17\t0.000000\t0.000000\t-80.300000\t0.000000\t47.410000\t8.555000\t120.000000\t1
"""


@pytest.fixture
def sim():
    with start_stub(speedup=50.0) as handle:
        yield handle


def mavproxy_upload(m, loader, texts=None, timeout_s=20.0):
    """What MAVProxy's wp module does: clear, send the count, answer each MISSION_REQUEST from the loader."""
    m.waypoint_clear_all_send()
    assert wait_for(m, "MISSION_ACK").type == 0
    m.waypoint_count_send(loader.count())
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = m.recv_match(type=["MISSION_REQUEST", "MISSION_ACK", "STATUSTEXT"], blocking=True, timeout=0.25)
        if msg is None:
            continue
        if msg.get_type() == "STATUSTEXT":
            if texts is not None:
                texts.append(msg.text)
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type == MAVLINK.MAV_MISSION_INVALID_SEQUENCE:
                continue  # a re-sent item the vehicle already had (re-request raced our answer): the upload goes on
            return msg
        w = loader.wp(msg.seq)
        w.target_system, w.target_component = m.target_system, m.target_component
        m.mav.send(w)
    return None


def mavproxy_download(m, timeout_s=20.0):
    loader = mavwp.MAVWPLoader(target_system=m.target_system, target_component=m.target_component)
    m.waypoint_request_list_send()
    cnt = wait_for(m, "MISSION_COUNT", timeout_s=timeout_s)
    for i in range(cnt.count):
        m.waypoint_request_send(i)
        w = wait_for(m, "MISSION_ITEM", lambda x: x.seq == i, timeout_s)
        loader.set(w, i)
    m.mav.mission_ack_send(m.target_system, m.target_component, 0)
    return loader


def test_mavwploader_upload_and_download_round_trip(sim, tmp_path):
    src = tmp_path / "mission.txt"
    src.write_text(QGC_WPL)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(src)) == 5
    m = connect(sim.connection_string)
    try:
        texts = []
        ack = mavproxy_upload(m, loader, texts)
        assert ack is not None and ack.type == MAVLINK.MAV_MISSION_ACCEPTED
        assert any("MISSION_ITEM_INT" in t for t in texts)   # float MISSION_ITEM earns ArduPilot's warning
        back = mavproxy_download(m)
        out = tmp_path / "back.txt"
        back.save(str(out))
        rows = [line.split("\t") for line in out.read_text().splitlines()[1:]]
    finally:
        m.close()
    assert len(rows) == 5
    # seq 0 is the vehicle's home, not the uploaded placeholder
    assert float(rows[0][8]) == pytest.approx(HOME[0], abs=1e-6) and float(rows[0][10]) == pytest.approx(HOME[2])
    assert rows[0][2] == "0"
    assert [r[2] for r in rows[1:]] == ["3", "3", "3", "3"]          # downloads use frame 3, not 6
    assert [int(r[3]) for r in rows] == [16, 22, 16, 18, 17]
    # LOITER_TURNS: 3.6 turns -> 3, radius -312 -> -310 (10 m steps above 255 m), exit flag 1
    assert (float(rows[3][4]), float(rows[3][6]), float(rows[3][7])) == (3.0, -310.0, 1.0)
    assert float(rows[4][6]) == -80.0                                  # LOITER_UNLIM whole metres
    # float MISSION_ITEM: float32 degrees, truncated to degE7 -> a few 1e-7 deg lost, as on ArduPilot
    assert float(rows[2][8]) == pytest.approx(47.405, abs=5e-6) and float(rows[2][9]) == pytest.approx(8.552, abs=5e-6)
    assert sim.vehicle.mission[3].command == 18 and sim.vehicle.mission[3].param3 == -310.0


def test_int_download_frames_and_home(sim):
    m = connect(sim.connection_string)
    try:
        items = [item_int(0, 16, 0, 0, 0), item_int(1, 16, LAT, LON, 50.0, frame=5),
                 item_int(2, 16, LAT, LON, 60.0, frame=6), item_int(3, 16, LAT, LON, 70.0, frame=11)]
        assert upload(m, items).type == 0
        got = download(m)
        assert [g.frame for g in got] == [0, 0, 3, 10]
        assert (got[0].x, got[0].y, got[0].z) == (int(round(HOME[0] * 1e7)), int(round(HOME[1] * 1e7)), HOME[2])
        assert got[1].x == int(round(LAT * 1e7)) and got[1].z == 50.0
    finally:
        m.close()


@pytest.mark.parametrize("bad,result", [
    (dict(command=18, p4=math.nan, p3=60.0, p1=1.0), MAVLINK.MAV_MISSION_INVALID_PARAM4),
    (dict(command=18, p2=math.nan, p3=60.0, p1=1.0), MAVLINK.MAV_MISSION_INVALID_PARAM2),
    (dict(command=16, p1=math.nan), MAVLINK.MAV_MISSION_INVALID_PARAM1),
    (dict(command=16, frame=1), MAVLINK.MAV_MISSION_UNSUPPORTED_FRAME),
    (dict(command=16, frame=8), MAVLINK.MAV_MISSION_UNSUPPORTED_FRAME),
    (dict(command=12345), MAVLINK.MAV_MISSION_UNSUPPORTED),
])
def test_rejections_carry_the_right_result(sim, bad, result):
    m = connect(sim.connection_string)
    try:
        cmd = bad.pop("command")
        frame = bad.pop("frame", 6)
        items = [item_int(0, 16, *HOME), item_int(1, cmd, LAT, LON, 100.0, frame=frame, **bad)]
        ack = upload(m, items)
        assert ack is not None and ack.type == result
    finally:
        m.close()


def test_nan_param4_waypoint_accepted(sim):
    m = connect(sim.connection_string)
    try:
        ack = upload(m, [item_int(0, 16, *HOME), item_int(1, 16, LAT, LON, 100.0, p4=math.nan)])
        assert ack.type == 0
    finally:
        m.close()


def test_no_space():
    with start_stub(mission_capacity=10) as sim:
        m = connect(sim.connection_string)
        try:
            m.mav.mission_count_send(m.target_system, m.target_component, 11, 0)
            ack = wait_for(m, "MISSION_ACK")
            assert ack.type == MAVLINK.MAV_MISSION_NO_SPACE
            txt = wait_for(m, "STATUSTEXT", lambda t: "10 items" in t.text, timeout_s=5.0)
            assert txt is not None
            ack = upload(m, [item_int(i, 16, LAT, LON, 100.0) for i in range(10)])
            assert ack.type == 0
        finally:
            m.close()


def test_rerequest_then_cancel_after_silence():
    with start_stub(speedup=40.0) as sim:
        m = connect(sim.connection_string)
        try:
            m.mav.mission_count_send(m.target_system, m.target_component, 3, 0)
            reqs = []
            ack = None
            deadline = time.monotonic() + 30.0
            while ack is None and time.monotonic() < deadline:
                msg = m.recv_match(type=["MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=0.25)
                if msg is None:
                    continue
                if msg.get_type() == "MISSION_ACK":
                    ack = msg
                else:
                    reqs.append(msg)
            assert ack is not None and ack.type == MAVLINK.MAV_MISSION_OPERATION_CANCELLED
            assert all(r.seq == 0 for r in reqs)
            assert 7 <= len(reqs) <= 9              # first request + one per ~1 s of the ~8 s (sim) wait
            # the server is free again: a download works
            assert len(download(m)) == 1
        finally:
            m.close()


def test_non_atomic_upload_leaves_old_and_new_mixed(sim):
    m = connect(sim.connection_string)
    try:
        old = [item_int(0, 16, *HOME)] + [item_int(i, 16, LAT, LON, 10.0 * i) for i in range(1, 6)]
        assert upload(m, old).type == 0
        new = [item_int(0, 16, *HOME), item_int(1, 16, LAT, LON, 111.0), item_int(2, 18, LAT, LON, 222.0, p4=math.nan),
               item_int(3, 16, LAT, LON, 333.0), item_int(4, 16, LAT, LON, 444.0)]
        ack = upload(m, new)
        assert ack.type == MAVLINK.MAV_MISSION_INVALID_PARAM4
        got = download(m)
        assert [g.z for g in got[1:]] == [111.0, 20.0, 30.0, 40.0]   # truncated to 5, head new, tail old
    finally:
        m.close()


def test_wrong_sequence_is_refused_and_upload_continues(sim):
    m = connect(sim.connection_string)
    try:
        m.mav.mission_count_send(m.target_system, m.target_component, 2, 0)
        assert wait_for(m, "MISSION_REQUEST").seq == 0
        m.mav.send(item_int(1, 16, LAT, LON, 10.0))
        assert wait_for(m, "MISSION_ACK").type == MAVLINK.MAV_MISSION_INVALID_SEQUENCE
        m.mav.send(item_int(0, 16, LAT, LON, 10.0))
        assert wait_for(m, "MISSION_REQUEST", lambda r: r.seq == 1) is not None
        m.mav.send(item_int(1, 16, LAT, LON, 10.0))
        assert wait_for(m, "MISSION_ACK").type == 0
    finally:
        m.close()


def test_second_client_denied_during_upload(sim):
    a = connect(sim.connection_string, sysid=250)
    b = connect(sim.connection_string, sysid=251)
    try:
        a.mav.mission_count_send(a.target_system, a.target_component, 2, 0)
        assert wait_for(a, "MISSION_REQUEST") is not None
        drain(b)
        b.mav.mission_request_list_send(b.target_system, b.target_component, 0)
        assert wait_for(b, "MISSION_ACK").type == MAVLINK.MAV_MISSION_DENIED
        b.mav.mission_count_send(b.target_system, b.target_component, 1, 0)
        assert wait_for(b, "MISSION_ACK").type == MAVLINK.MAV_MISSION_DENIED
        for i in range(2):
            a.mav.send(item_int(i, 16, LAT, LON, 10.0))
        assert wait_for(a, "MISSION_ACK").type == 0
    finally:
        a.close()
        b.close()


def test_set_current_both_ways_and_clear(sim):
    m = connect(sim.connection_string)
    try:
        assert upload(m, [item_int(i, 16, LAT, LON, 100.0) for i in range(4)]).type == 0
        m.waypoint_set_current_send(2)
        cur = wait_for(m, "MISSION_CURRENT", lambda c: c.seq == 2)
        assert cur is not None and cur.total == 3
        with sim.lock:
            assert sim.vehicle.current_seq == 2
        ack = command(m, MAVLINK.MAV_CMD_DO_SET_MISSION_CURRENT, 3)
        assert ack.result == MAVLINK.MAV_RESULT_ACCEPTED
        with sim.lock:
            assert sim.vehicle.current_seq == 3
        ack = command(m, MAVLINK.MAV_CMD_DO_SET_MISSION_CURRENT, 9)
        assert ack.result == MAVLINK.MAV_RESULT_FAILED
        got = download(m)
        assert [g.current for g in got] == [0, 0, 0, 1]
        m.waypoint_clear_all_send()
        assert wait_for(m, "MISSION_ACK").type == 0
        m.waypoint_request_list_send()
        assert wait_for(m, "MISSION_COUNT").count == 0
    finally:
        m.close()


def test_clear_refused_while_flying_auto(sim):
    m = connect(sim.connection_string)
    try:
        assert upload(m, [item_int(i, 16, LAT, LON, 100.0) for i in range(3)]).type == 0
        assert command(m, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        assert command(m, MAVLINK.MAV_CMD_MISSION_START).result == 0
        m.waypoint_clear_all_send()
        assert wait_for(m, "MISSION_ACK").type == MAVLINK.MAV_MISSION_ERROR
    finally:
        m.close()


def test_fence_and_rally_answers(sim):
    m = connect(sim.connection_string)
    try:
        m.mav.mission_request_list_send(m.target_system, m.target_component, MAVLINK.MAV_MISSION_TYPE_FENCE)
        cnt = wait_for(m, "MISSION_COUNT")
        assert cnt.count == 0 and cnt.mission_type == MAVLINK.MAV_MISSION_TYPE_FENCE
        rally = [item_int(0, MAVLINK.MAV_CMD_NAV_RALLY_POINT, LAT, LON, 80.0, mission_type=2)]
        m.mav.mission_count_send(m.target_system, m.target_component, 1, 2)
        req = wait_for(m, "MISSION_REQUEST")
        assert req.mission_type == 2
        m.mav.send(rally[0])
        ack = wait_for(m, "MISSION_ACK")
        assert ack.type == 0 and ack.mission_type == 2
        got = download(m, mission_type=2)
        assert len(got) == 1 and got[0].command == MAVLINK.MAV_CMD_NAV_RALLY_POINT
        m.mav.mission_request_list_send(m.target_system, m.target_component, 9)
        assert wait_for(m, "MISSION_ACK").type == MAVLINK.MAV_MISSION_UNSUPPORTED
    finally:
        m.close()


def test_mission_item_reached_and_current_stream(sim):
    m = connect(sim.connection_string)
    try:
        assert upload(m, [item_int(i, 16, LAT, LON, 100.0) for i in range(4)]).type == 0
        assert command(m, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        assert command(m, MAVLINK.MAV_CMD_MISSION_START).result == 0
        reached = wait_for(m, "MISSION_ITEM_REACHED")
        assert reached is not None and reached.seq >= 1
        cur = wait_for(m, "MISSION_CURRENT", lambda c: c.seq > reached.seq)
        assert cur is not None and cur.mission_state == MAVLINK.MISSION_STATE_ACTIVE and cur.mission_mode == 1
    finally:
        m.close()


def test_same_gcs_restarts_upload_from_a_new_link(sim):
    a = connect(sim.connection_string, sysid=250)
    b = connect(sim.connection_string, sysid=250)        # the same GCS id, reconnected (new port)
    try:
        a.mav.mission_count_send(a.target_system, a.target_component, 3, 0)
        assert wait_for(a, "MISSION_REQUEST") is not None
        a.close()
        assert upload(b, [item_int(i, 16, LAT, LON, 40.0 + i) for i in range(2)]).type == 0
        assert [g.z for g in download(b)[1:]] == [41.0]
    finally:
        b.close()
