"""MissionStore on its own (no sockets): conversion, quantisation and the upload state machine with an
injected clock."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from loiterpath.sim import mission_store as ms

HOME = (47.397742, 8.545594, 488.0)


def item(seq, command=16, frame=6, p1=0.0, p2=0.0, p3=0.0, p4=0.0, lat=47.4, lon=8.55, alt=100.0, mission_type=0,
         current=0):
    return SimpleNamespace(seq=seq, frame=frame, command=command, current=current, autocontinue=1, param1=p1,
                           param2=p2, param3=p3, param4=p4, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)),
                           z=alt, mission_type=mission_type)


def names(outs):
    return [(o.name, o.fields.get("type", o.fields.get("seq"))) for o in outs]


def store(**kw):
    return ms.MissionStore(lambda: HOME, **kw)


def upload_all(s, items, link="L", t=0.0):
    outs = s.handle(link, "MISSION_COUNT", SimpleNamespace(count=len(items), mission_type=0), 255, 190, t)
    for it in items:
        assert outs[-1].name == "MISSION_REQUEST", outs
        assert outs[-1].fields["seq"] == it.seq
        outs = s.handle(link, "MISSION_ITEM_INT", it, 255, 190, t)
    return outs


@pytest.mark.parametrize("p1,p3,p4,want", [
    (2.7, 80.4, 0.0, (2.0, 0.0, 80.0, 0.0)),          # turns truncated, whole metres
    (3.0, -120.9, 1.0, (3.0, 0.0, -120.0, 1.0)),      # sign = direction, xtrack exit flag
    (1.0, 255.0, 0.5, (1.0, 0.0, 255.0, 1.0)),        # 255 m still whole metres
    (1.0, 256.0, 0.0, (1.0, 0.0, 250.0, 0.0)),        # above 255 m: rounded DOWN to 10 m steps
    (1.0, 1234.0, -1.0, (1.0, 0.0, 1230.0, 0.0)),
    (1.0, -3000.0, 0.0, (1.0, 0.0, -2550.0, 0.0)),    # at most 2550 m
    (300.0, 60.0, 0.0, (255.0, 0.0, 60.0, 0.0)),      # at most 255 turns
    (0.5, 60.0, 0.0, (0.5, 0.0, 60.0, 0.0)),          # fractional turns in 1/256 (master since 2024)
])
def test_loiter_turns_quantisation(p1, p3, p4, want):
    res, stored = ms.convert_item(ms.WireItem(seq=1, frame=6, command=18, param1=p1, param2=7.0, param3=p3,
                                              param4=p4, x=474000000, y=85500000, z=100.0))
    assert res == ms.MAV_MISSION_ACCEPTED
    assert (stored.param1, stored.param2, stored.param3, stored.param4) == want
    assert stored.frame == 3


def test_other_command_storage():
    _, wp = ms.convert_item(ms.WireItem(1, 6, 16, 5.0, 300.0, 12.7, math.nan, 1, 2, 100.126))
    assert (wp.param1, wp.param2, wp.param3, wp.param4) == (0.0, 255.0, 12.0, 0.0)
    assert wp.z == pytest.approx(100.12)
    _, lt = ms.convert_item(ms.WireItem(1, 5, 19, 30.9, 0.0, -150.0, 1.0, 1, 2, 500.0))
    assert (lt.param1, lt.param3, lt.param4, lt.frame) == (30.0, -1.0, 1.0, 0)   # LOITER_TIME radius not kept
    _, lu = ms.convert_item(ms.WireItem(1, 11, 17, 0.0, 0.0, -99.5, 0.0, 1, 2, 50.0))
    assert (lu.param3, lu.frame) == (-99.0, 10)


@pytest.mark.parametrize("command,params,want", [
    (16, (0, 0, 0, math.nan), ms.MAV_MISSION_ACCEPTED),
    (16, (0, 0, math.nan, 0), ms.MAV_MISSION_INVALID_PARAM1 + 2),
    (18, (1, 0, 50, math.nan), ms.MAV_MISSION_INVALID_PARAM1 + 3),
    (18, (math.nan, 0, 50, 0), ms.MAV_MISSION_INVALID_PARAM1),
    (17, (0, 0, 50, math.nan), ms.MAV_MISSION_INVALID_PARAM1 + 3),   # ArduPilot: LOITER_UNLIM takes no NaN
    (22, (0, math.inf, 0, 0), ms.MAV_MISSION_INVALID_PARAM1 + 1),
    (21, (0, 0, 0, math.nan), ms.MAV_MISSION_ACCEPTED),
    (0, (0, 0, 0, 0), ms.MAV_MISSION_INVALID),
    (31337, (0, 0, 0, 0), ms.MAV_MISSION_UNSUPPORTED),
])
def test_nan_and_command_rules(command, params, want):
    res, _ = ms.convert_item(ms.WireItem(1, 6, command, *params, x=474000000, y=85500000, z=100.0))
    assert res == want


@pytest.mark.parametrize("frame,want", [(0, 0), (2, 0), (5, 0), (3, 3), (6, 3), (10, 10), (11, 10), (1, None),
                                        (4, None), (7, None), (8, None)])
def test_frames(frame, want):
    res, stored = ms.convert_item(ms.WireItem(1, frame, 16, x=474000000, y=85500000, z=100.0))
    if want is None:
        assert res == ms.MAV_MISSION_UNSUPPORTED_FRAME
    else:
        assert res == ms.MAV_MISSION_ACCEPTED and stored.frame == want


def test_location_range_checks():
    assert ms.convert_item(ms.WireItem(1, 6, 16, x=900000001, y=0, z=1))[0] == ms.MAV_MISSION_INVALID_PARAM5_X
    assert ms.convert_item(ms.WireItem(1, 6, 16, x=0, y=-1800000001, z=1))[0] == ms.MAV_MISSION_INVALID_PARAM6_Y
    assert ms.convert_item(ms.WireItem(1, 6, 16, x=0, y=0, z=math.nan))[0] == ms.MAV_MISSION_INVALID_PARAM7
    assert ms.convert_item(ms.WireItem(1, 6, 16, x=0, y=0, z=90000.0))[0] == ms.MAV_MISSION_INVALID_PARAM7


def test_home_item_zero_not_stored_and_count_includes_it():
    s = store()
    outs = upload_all(s, [item(0, lat=10.0, lon=10.0, alt=5.0), item(1), item(2, command=18, p1=1, p3=60)])
    assert names(outs)[-1] == ("MISSION_ACK", ms.MAV_MISSION_ACCEPTED)
    assert s.count() == 3
    home = s.wire_item(0)
    assert (home.x, home.y, home.z, home.frame, home.command) == (473977420, 85455940, 488.0, 0, 16)
    items = s.items()
    assert items[0].lat_deg == pytest.approx(HOME[0]) and items[2].command == 18


def test_rerequest_and_cancel_with_injected_clock():
    s = store()
    outs = s.handle("L", "MISSION_COUNT", SimpleNamespace(count=3, mission_type=0), 255, 190, 100.0)
    assert names(outs) == [("MISSION_REQUEST", 0)]
    assert s.update(100.9) == []
    assert names(s.update(101.05)) == [("MISSION_REQUEST", 0)]          # re-request after ~1 s
    outs = s.handle("L", "MISSION_ITEM_INT", item(0), 255, 190, 101.5)
    assert names(outs) == [("MISSION_REQUEST", 1)]
    reqs = [o for t in range(16, 95) for o in s.update(101.5 + t / 10.0)]
    assert all(o.fields["seq"] == 1 for o in reqs if o.name == "MISSION_REQUEST")
    assert 6 <= sum(o.name == "MISSION_REQUEST" for o in reqs) <= 8
    acks = [o for o in reqs if o.name == "MISSION_ACK"]
    assert [a.fields["type"] for a in acks] == [ms.MAV_MISSION_OPERATION_CANCELLED]   # after ~8 s of silence
    assert not s.receiving()


def test_non_atomic_upload_leaves_mixed_mission():
    s = store()
    upload_all(s, [item(i, alt=10.0 * i) for i in range(6)])
    assert s.count() == 6
    outs = s.handle("L", "MISSION_COUNT", SimpleNamespace(count=5, mission_type=0), 255, 190, 0.0)
    assert s.count() == 5                                                 # truncated at once
    outs = s.handle("L", "MISSION_ITEM_INT", item(0), 255, 190, 0.0)
    outs = s.handle("L", "MISSION_ITEM_INT", item(1, alt=111.0), 255, 190, 0.0)
    outs = s.handle("L", "MISSION_ITEM_INT", item(2, frame=1), 255, 190, 0.0)   # refused midway
    assert names(outs) == [("MISSION_ACK", ms.MAV_MISSION_UNSUPPORTED_FRAME)]
    assert not s.receiving()
    assert [s.wire_item(i).z for i in range(1, 5)] == [111.0, 20.0, 30.0, 40.0]   # new head, old tail


def test_wrong_seq_and_wrong_sender():
    s = store()
    s.handle("L", "MISSION_COUNT", SimpleNamespace(count=2, mission_type=0), 255, 190, 0.0)
    assert names(s.handle("L", "MISSION_ITEM_INT", item(1), 255, 190, 0.0)) == [
        ("MISSION_ACK", ms.MAV_MISSION_INVALID_SEQUENCE)]
    assert s.receiving()
    assert names(s.handle("L2", "MISSION_COUNT", SimpleNamespace(count=2, mission_type=0), 254, 190, 0.0)) == [
        ("MISSION_ACK", ms.MAV_MISSION_DENIED)]
    assert names(s.handle("L2", "MISSION_REQUEST_LIST", SimpleNamespace(mission_type=0), 254, 190, 0.0)) == [
        ("MISSION_ACK", ms.MAV_MISSION_DENIED)]
    assert names(s.handle("L", "MISSION_ITEM_INT", item(0), 254, 190, 0.0)) == [("MISSION_ACK", ms.MAV_MISSION_DENIED)]
    assert names(s.handle("L", "MISSION_ITEM_INT", item(0), 255, 190, 0.0))[-1] == ("MISSION_REQUEST", 1)


def test_no_space_and_clear():
    s = store(capacity=5)
    outs = s.handle("L", "MISSION_COUNT", SimpleNamespace(count=6, mission_type=0), 255, 190, 0.0)
    assert ("MISSION_ACK", ms.MAV_MISSION_NO_SPACE) in names(outs)
    upload_all(s, [item(i) for i in range(5)])
    running = {"v": True}
    s2 = ms.MissionStore(lambda: HOME, mission_running=lambda: running["v"])
    upload_all(s2, [item(i) for i in range(3)])
    assert names(s2.handle("L", "MISSION_CLEAR_ALL", SimpleNamespace(mission_type=0), 255, 190, 0.0)) == [
        ("MISSION_ACK", ms.MAV_MISSION_ERROR)]                           # not while the mission runs
    running["v"] = False
    assert names(s2.handle("L", "MISSION_CLEAR_ALL", SimpleNamespace(mission_type=0), 255, 190, 0.0)) == [
        ("MISSION_ACK", ms.MAV_MISSION_ACCEPTED)]
    assert s2.count() == 0 and s2.wire_item(0).command == 16             # home still readable


def test_request_beyond_end_educates_with_count():
    s = store()
    outs = s.handle("L", "MISSION_REQUEST_INT", SimpleNamespace(seq=7, mission_type=0), 255, 190, 0.0)
    assert [o.name for o in outs] == ["MISSION_COUNT", "MISSION_ACK"]
    assert outs[0].fields["count"] == 1 and outs[1].fields["type"] == ms.MAV_MISSION_ERROR


def test_fence_is_atomic_and_rally_checks_commands():
    s = store()
    fence = [item(i, command=5001, p1=4, mission_type=1) for i in range(4)]
    s.handle("L", "MISSION_COUNT", SimpleNamespace(count=4, mission_type=1), 255, 190, 0.0)
    for it in fence[:3]:
        s.handle("L", "MISSION_ITEM_INT", it, 255, 190, 0.0)
    assert s.count(1) == 0                                                # nothing until complete
    outs = s.handle("L", "MISSION_ITEM_INT", fence[3], 255, 190, 0.0)
    assert names(outs)[-1] == ("MISSION_ACK", 0) and s.count(1) == 4
    s.handle("L", "MISSION_COUNT", SimpleNamespace(count=1, mission_type=2), 255, 190, 0.0)
    outs = s.handle("L", "MISSION_ITEM_INT", item(0, command=16, mission_type=2), 255, 190, 0.0)
    assert names(outs) == [("MISSION_ACK", ms.MAV_MISSION_UNSUPPORTED)]
    outs = s.handle("L", "MISSION_COUNT", SimpleNamespace(count=1, mission_type=7), 255, 190, 0.0)
    assert names(outs) == [("MISSION_ACK", ms.MAV_MISSION_UNSUPPORTED)]
