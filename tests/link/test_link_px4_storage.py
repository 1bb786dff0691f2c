"""Upload verify against PX4's storage rules, with the protocol peer acting as PX4.

On real PX4 SITL (v1.18 beta) a mission whose NAV_TAKEOFF has param1 = 15 failed its verify
("param1 sent 15.0 stored 0.0"): PX4 keeps only some fields of an item with a position (the peer
models which, from PX4's mavlink_mission.cpp). The verify must accept what PX4 does not store and
still catch a stored field that changed.
"""

from __future__ import annotations

import math

import pytest
from link_support import HOME

from loiterpath.link import MissionMismatch, download, upload
from loiterpath.link.mission import compare_items
from loiterpath.mission.items import Mission, MissionItem

F = 6   # MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _at(i: float) -> dict:
    return dict(lat_deg=HOME[0] + 1e-3 * i, lon_deg=HOME[1] + 2e-3 * i, alt_m=100.0 + i)


def test_takeoff_pitch_not_stored_by_px4_still_verifies(linked):
    # the reproduction from issue 15
    peer, link = linked(autopilot="px4")
    mission = Mission((MissionItem(22, frame=F, param1=15.0, **_at(0)), MissionItem(16, frame=F, **_at(1))), "px4")
    res = upload(link, mission)
    assert res.verified
    assert peer.stored_mission()[0]["p1"] == 0.0          # PX4 really dropped it


def _px4_mission() -> Mission:
    return Mission((
        MissionItem(22, frame=F, param1=15.0, param4=float("nan"), **_at(0)),     # pitch dropped, yaw NaN kept
        MissionItem(16, frame=F, param1=2.0, param2=10.0, param3=5.0, param4=-90.0, **_at(1)),  # pass-by dropped
        MissionItem(178, frame=2, param1=0.0, param2=25.0, param3=-1.0),            # MISSION frame: all kept
        MissionItem(19, frame=F, param1=30.5, param2=0.7, param3=-120.0, param4=1.0, **_at(2)),  # flags 0/1
        MissionItem(31, frame=F, param1=0.2, param2=-80.0, param3=4.0, **_at(3)),
        MissionItem(21, frame=F, param1=40.0, param2=1.0, param4=450.0, **_at(4)),  # abort alt dropped, yaw wraps
        MissionItem(17, frame=F, param1=3.0, param3=150.0, param4=float("nan"), **_at(5)),
    ), "px4")


def test_px4_storage_rules_round_trip(linked):
    peer, link = linked(autopilot="px4")
    mission = _px4_mission()
    res = upload(link, mission)
    assert res.verified
    stored = peer.stored_mission()
    assert stored[1]["p3"] == 0.0 and stored[1]["p4"] == pytest.approx(270.0, abs=1e-3)
    assert stored[3]["p2"] == 1.0 and stored[5]["p4"] == pytest.approx(90.0, abs=1e-3)
    assert math.isnan(stored[6]["p4"]) and stored[6]["p1"] == 0.0
    assert {it["frame"] for it in stored if it["command"] != 178} == {6}      # INT frames on download
    got = download(link)
    assert len(got.items) == len(mission.items)


@pytest.mark.parametrize("seq, field, delta, what", [
    (1, "p2", 3.0, "param2"),        # the waypoint's acceptance radius is stored: a change is caught
    (3, "p3", 10.0, "param3"),       # the loiter radius
    (1, "p4", 5.0, "param4"),        # the yaw, beyond the wrap
    (2, "p2", 1.0, "param2"),        # a MISSION-frame item keeps everything
    (0, "z", 5.0, "altitude"),
])
def test_px4_verify_still_catches_stored_changes(linked, seq, field, delta, what):
    _, link = linked(autopilot="px4", corrupt=(seq, field, delta))
    with pytest.raises(MissionMismatch, match=what):
        upload(link, _px4_mission())


def test_dropped_field_may_read_back_as_sent_or_zero_but_nothing_else():
    sent = MissionItem(16, frame=F, param3=5.0, **_at(1))
    assert compare_items(sent, MissionItem(16, frame=F, param3=0.0, **_at(1)), "px4") == []
    assert compare_items(sent, MissionItem(16, frame=F, param3=5.0, **_at(1)), "px4") == []
    assert compare_items(sent, MissionItem(16, frame=F, param3=7.0, **_at(1)), "px4")
    flag = MissionItem(19, frame=F, param1=10.0, param2=0.4, param3=90.0, **_at(1))
    assert compare_items(flag, MissionItem(19, frame=F, param1=10.0, param2=1.0, param3=90.0, **_at(1)), "px4") == []
    assert compare_items(flag, MissionItem(19, frame=F, param1=10.0, param2=0.0, param3=90.0, **_at(1)), "px4")
