"""Mission protocol client against the loopback protocol peer."""

from __future__ import annotations

import hashlib

import time

import pytest
from link_support import HOME, make_mission

from loiterpath.errors import InputError
from loiterpath.link import (LinkLost, MissionMismatch, NoHeartbeat, Rejected, SigningRejected, Timeout,
                             clear, connect, download, set_current, start_mission, upload)
from loiterpath.link.connection import signing_key_bytes
from loiterpath.link.mission import compare_missions, mission_result_name
from loiterpath.mission.items import Mission, MissionItem

FAST = dict(timeout_s=0.3, item_timeout_s=0.1, retries=2)


def test_ardupilot_round_trip_home_at_seq0(linked):
    peer, link = linked(autopilot="ardupilot")
    assert link.autopilot == "ardupilot"
    mission = make_mission(20)
    seen = []
    res = upload(link, mission, progress=lambda d, t, w: seen.append((d, t)))
    assert res.verified and res.ack_received
    assert res.count == 21 and res.requests >= 21
    assert seen[-1][0] == seen[-1][1]
    stored = peer.stored_mission()
    assert len(stored) == 20  # uploaded item 0 (home placeholder) not stored
    assert stored[0]["x"] == mission.items[1].lat_e7
    got = download(link)
    assert got.has_home and len(got.items) == 21
    assert got.items[0].lat_e7 == round(HOME[0] * 1e7)  # seq 0 is the vehicle's own home
    assert got.items[1].frame == 3  # 6 comes back as 3
    assert compare_missions(mission, got) == []
    assert peer.stats["mavlink1_in"] == 0 and peer.stats["mavlink2_in"] > 0  # MAVLink 2 forced


def test_px4_round_trip_no_home(linked):
    peer, link = linked(autopilot="px4")
    assert link.autopilot == "px4"
    mission = make_mission(8, "px4")
    res = upload(link, mission)
    assert res.verified
    stored = peer.stored_mission()
    assert len(stored) == 8 and stored[0]["x"] == mission.items[0].lat_e7
    assert peer.request_kind == "MISSION_REQUEST_INT"
    got = download(link)
    assert not got.has_home and len(got.items) == 8


def test_conventions_checked(linked):
    _, link = linked(autopilot="px4")
    with pytest.raises(InputError, match="ArduPilot"):
        upload(link, make_mission(3, "ardupilot"))


def test_repeated_requests_answered_again(linked):
    peer, link = linked(repeat_requests=frozenset({1, 4, 10}))
    mission = make_mission(10)
    res = upload(link, mission)
    assert res.verified
    assert res.repeated_requests >= 3


def test_out_of_order_requests_answered(linked):
    order = [0, 3, 1, 2, 5, 4, 7, 6]
    peer, link = linked(autopilot="px4", request_order=order)
    res = upload(link, make_mission(8, "px4"))
    assert res.verified


@pytest.mark.parametrize("code", [c for c in range(1, 16) if c != 13])
def test_each_error_ack_mid_upload(linked, code):
    peer, link = linked(error_at_item=(3, code))
    with pytest.raises(Rejected) as ei:
        upload(link, make_mission(6), **FAST)
    err = ei.value
    assert err.code == code and err.code_name == mission_result_name(code)
    assert err.code_name in str(err) and "item 3" in str(err)
    assert err.mission_may_be_partial  # ArduPilot stored items 1..2 already
    assert "partial" in str(err)


def test_error_ack_px4_keeps_old_mission(linked):
    peer, link = linked(autopilot="px4", error_at_item=(2, 5))
    with pytest.raises(Rejected) as ei:
        upload(link, make_mission(6, "px4"), **FAST)
    assert not ei.value.mission_may_be_partial
    assert "MAV_MISSION_INVALID" in str(ei.value)


def test_invalid_sequence_is_recoverable_but_bounded(linked):
    # the peer sends INVALID_SEQUENCE and then abandons the upload: the client keeps waiting, then
    # gives up after its retries (bounded), never claiming success.
    peer, link = linked(error_at_item=(2, 13))
    with pytest.raises(Timeout) as ei:
        upload(link, make_mission(6), **FAST)
    assert ei.value.mission_may_be_partial


def test_error_ack_in_reply_to_count_not_partial(linked):
    peer, link = linked(error_at_count=14)
    with pytest.raises(Rejected) as ei:
        upload(link, make_mission(4), **FAST)
    assert ei.value.code_name == "MAV_MISSION_DENIED"
    assert "MISSION_COUNT" in str(ei.value)
    assert not ei.value.mission_may_be_partial


def test_no_space(linked):
    peer, link = linked(capacity=10)
    t0 = time.monotonic()
    with pytest.raises(Rejected, match="MAV_MISSION_NO_SPACE") as ei:
        upload(link, make_mission(30), **FAST)
    # a real capacity is final at once, and named
    assert "at most 10 items" in str(ei.value)
    assert time.monotonic() - t0 < 2.0
    assert not ei.value.mission_may_be_partial


def test_storage_not_ready_after_boot_is_waited_out(linked):
    """Reproduction (issue 13): ArduPlane answers MISSION_COUNT with NO_SPACE ("Only 0 items are
    supported") for about a second after its first HEARTBEAT; that is "not yet", not a refusal."""
    peer, link = linked(not_ready_s=1.0)
    res = upload(link, make_mission(4), **FAST)
    assert res.verified
    assert any("not ready" in n for n in res.notes)


def test_storage_that_never_gets_ready_fails_with_the_reason(linked):
    peer, link = linked(not_ready_s=60.0)
    with pytest.raises(Rejected, match="never became ready") as ei:
        upload(link, make_mission(4), not_ready_s=0.8, **FAST)
    assert ei.value.code_name == "MAV_MISSION_NO_SPACE"


def test_peer_stops_answering_times_out(linked):
    peer, link = linked(stop_after_items=3)
    with pytest.raises(Timeout) as ei:
        upload(link, make_mission(8), **FAST)
    assert not isinstance(ei.value, LinkLost)  # heartbeats still arrive
    assert ei.value.mission_may_be_partial and "partial" in str(ei.value)


def test_lost_link_mid_upload(linked):
    peer, link = linked(silent_after_items=3)
    with pytest.raises(LinkLost) as ei:
        upload(link, make_mission(8), **FAST)
    assert "lost link" in str(ei.value) and ei.value.mission_may_be_partial


def test_no_request_after_count(linked):
    peer, link = linked(stop_after_items=0)
    peer.quiet_mission = True
    with pytest.raises(Timeout, match="MISSION_COUNT"):
        upload(link, make_mission(3), **FAST)


def test_mismatch_on_download_detected(linked):
    peer, link = linked(corrupt=(3, "x", 50))
    with pytest.raises(MissionMismatch) as ei:
        upload(link, make_mission(6))
    err = ei.value
    assert err.mission_may_be_partial
    assert any("item 3" in d and "latitude" in d for d in err.differences)


def test_mismatch_radius_detected(linked):
    peer, link = linked(corrupt=(5, "p3", -10.0))
    with pytest.raises(MissionMismatch, match="radius"):
        upload(link, make_mission(5))


def test_storage_quantisation_tolerated(linked):
    peer, link = linked()
    items = [MissionItem(16, frame=0, lat_deg=HOME[0], lon_deg=HOME[1]),
             MissionItem(16, param1=5.0, param2=30.7, param4=45.0, lat_deg=-35.36, lon_deg=149.16,
                         alt_m=100.004),
             MissionItem(18, param1=3.9, param3=1234.0, lat_deg=-35.37, lon_deg=149.17, alt_m=120),
             MissionItem(18, param1=1, param3=-123.4, param4=1, lat_deg=-35.37, lon_deg=149.17, alt_m=120),
             MissionItem(17, param3=-256.6, lat_deg=-35.37, lon_deg=149.17, alt_m=120)]
    res = upload(link, Mission(tuple(items)))
    assert res.verified
    assert [s["p3"] for s in peer.stored_mission()[1:]] == [1230.0, -123.0, -256.0]


def test_lossy_link_still_verified(linked):
    peer, link = linked(drop=0.1, seed=3, rerequest_s=0.3)
    res = upload(link, make_mission(30), item_timeout_s=0.1)
    assert res.verified


def test_clear_set_current_start(linked):
    peer, link = linked()
    upload(link, make_mission(5))
    set_current(link, 2)
    assert peer.current_seq == 2
    start_mission(link)
    assert peer.mode == 10
    clear(link)
    assert peer.stored_mission() == []
    with pytest.raises(Rejected):
        set_current(link, 7)


def test_set_current_legacy_fallback(linked):
    peer, link = linked(unsupported_commands=frozenset({224}))
    upload(link, make_mission(5))
    set_current(link, 3)
    assert peer.current_seq == 3


def test_empty_mission_clears(linked):
    peer, link = linked()
    upload(link, make_mission(4))
    res = upload(link, Mission((MissionItem(16, frame=0),)))
    assert res.verified and peer.stored_mission() == []


def test_no_heartbeat():
    with pytest.raises(NoHeartbeat, match="no vehicle HEARTBEAT"):
        connect("udpin:127.0.0.1:0", timeout_s=0.5)


def test_signing_key_forms():
    assert signing_key_bytes("ab" * 32) == bytes.fromhex("ab" * 32)
    assert signing_key_bytes("secret words") == hashlib.sha256(b"secret words").digest()
    with pytest.raises(InputError):
        signing_key_bytes("")


def test_signing_accepted(linked):
    key = "correct horse battery staple"
    peer, link = linked(client_key=key, signing_key=signing_key_bytes(key))
    assert link.signed
    res = upload(link, make_mission(5))
    assert res.verified
    assert peer.conn.mav.signing.goodsig_count > 0


def test_signing_wrong_key_rejected(peer_factory):
    peer = peer_factory(signing_key=signing_key_bytes("the vehicle's key"))
    with pytest.raises(SigningRejected, match="signature"):
        connect(peer.connection_string, timeout_s=1.0, signing_key="not the key")


def test_unsigned_client_ignored_by_signing_vehicle(peer_factory):
    peer = peer_factory(signing_key=signing_key_bytes("k" * 10))
    link = connect(peer.connection_string, timeout_s=2.0)  # its heartbeats can be read unsigned
    try:
        with pytest.raises(Timeout, match="signing"):
            upload(link, make_mission(3), **FAST)
        assert peer.stored_mission() == []
        assert peer.stats["bad_data"] > 0  # unsigned packets rejected
    finally:
        link.close()


def test_wait_item_reached(linked):
    from loiterpath.link import set_mode, wait_item_reached

    peer, link = linked(speedup=30.0, heading_deg=90.0)
    lat, lon = peer.cfg.start[0], peer.cfg.start[1]
    items = [MissionItem(16, frame=0, lat_deg=HOME[0], lon_deg=HOME[1])]
    items += [MissionItem(16, lat_deg=lat, lon_deg=lon + 0.002 * (i + 1), alt_m=100.0) for i in range(3)]
    upload(link, Mission(tuple(items)))
    set_current(link, 1)
    set_mode(link, "AUTO")
    seen = []
    prog = wait_item_reached(link, 2, timeout_s=20.0, progress=lambda d, t, w: seen.append(d))
    assert (prog.reached is not None and prog.reached >= 2) or prog.current > 2
    assert 1 in peer.reached and 2 in peer.reached
    with pytest.raises(Timeout, match="not reached"):
        wait_item_reached(link, 9, timeout_s=0.5)


def test_compare_items_storage_rules():
    from loiterpath.link.mission import compare_items

    lt = MissionItem(19, param1=30.7, param3=-150.0, param4=1.0, lat_deg=1.0, lon_deg=2.0, alt_m=50.0)
    stored_ap = MissionItem(19, frame=3, param1=30.0, param3=-1.0, param4=1.0, lat_deg=1.0, lon_deg=2.0,
                            alt_m=50.0)
    assert compare_items(lt, stored_ap, "ardupilot") == []
    flipped = MissionItem(19, frame=3, param1=30.0, param3=1.0, param4=1.0, lat_deg=1.0, lon_deg=2.0, alt_m=50.0)
    assert any("direction" in d for d in compare_items(lt, flipped, "ardupilot"))
    # PX4 keeps floats: the same truncation is a difference there
    assert any("param1" in d for d in compare_items(lt, stored_ap, "px4"))
    wp = MissionItem(16, lat_deg=1.0, lon_deg=2.0, alt_m=50.0)
    assert compare_items(wp, MissionItem(16, frame=3, lat_deg=1.0 + 2e-7, lon_deg=2.0, alt_m=50.0),
                         "ardupilot")  # 2 units of 1e-7 deg is a difference
    assert compare_items(wp, MissionItem(16, frame=0, lat_deg=1.0, lon_deg=2.0, alt_m=50.0), "ardupilot")
    assert compare_items(wp, MissionItem(16, frame=3, lat_deg=1.0, lon_deg=2.0, alt_m=50.005), "ardupilot") == []
    assert compare_items(wp, MissionItem(16, frame=3, lat_deg=1.0, lon_deg=2.0, alt_m=50.5), "ardupilot")
    assert compare_items(wp, MissionItem(17, frame=3, lat_deg=1.0, lon_deg=2.0, alt_m=50.0), "ardupilot")
    frac = MissionItem(18, param1=0.3, param3=300.0, lat_deg=1.0, lon_deg=2.0, alt_m=50.0)
    assert compare_items(frac, MissionItem(18, frame=3, param1=76 / 256, param3=300.0, lat_deg=1.0,
                                           lon_deg=2.0, alt_m=50.0), "ardupilot") == []
    assert compare_items(frac, MissionItem(18, frame=3, param1=0.0, param3=310.0, lat_deg=1.0,
                                           lon_deg=2.0, alt_m=50.0), "ardupilot")


@pytest.mark.parametrize("bad", [dict(command=70000), dict(lat_deg=float("nan")), dict(lon_deg=200.0)])
def test_an_item_the_wire_cannot_carry_is_refused_before_anything_is_sent(linked, bad):
    """Reproduction (issue 15): a hand-built item with command 70000 or a NaN latitude died in the
    MAVLink encoder (struct.error / ValueError), after MISSION_COUNT had truncated the vehicle's mission."""
    from dataclasses import replace

    from loiterpath.errors import InputError

    peer, link = linked()
    mission = make_mission(3)
    items = list(mission.items)
    items[2] = replace(items[2], **bad)
    with pytest.raises(InputError, match="item 2"):
        upload(link, type(mission)(tuple(items), autopilot=mission.autopilot), **FAST)
    assert peer.upload_count is None or peer.upload_count == 0
