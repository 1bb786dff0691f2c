"""Download / verification against MISSION_ACKs that do not belong to the download (protocol peer).

ArduPilot answers a MISSION_ITEM_INT that arrives outside an upload with MISSION_ACK(ERROR): a late
(reordered or duplicated) copy of an upload item reaching it after the final ACK makes an ERROR that
may reach the verifying download at any moment. That must not fail a correct upload; a vehicle that
really refuses the download must still make it fail (Rejected, or a Timeout when it falls silent).
"""

from __future__ import annotations

import logging
import time

import pytest
from link_support import make_mission

from loiterpath.link import Rejected, Timeout, download, upload
from loiterpath.link.mission import compare_missions, item_to_message

FAST = dict(timeout_s=0.3, item_timeout_s=0.1, retries=2)
ERROR, UNSUPPORTED, DENIED, CANCELLED = 1, 3, 14, 15
FENCE = 1


@pytest.mark.parametrize("copies", [1, 4])
def test_late_upload_item_after_the_upload_is_ignored(linked, caplog, copies):
    peer, link = linked(answer_stray_items=True)
    mission = make_mission(6)
    assert upload(link, mission).verified
    for _ in range(copies):  # late copies of the last item, after the vehicle's final ACK
        link.send(item_to_message(link, mission.items[-1], len(mission.items) - 1))
    with caplog.at_level(logging.DEBUG, logger="loiterpath.link.mission"):
        stored = download(link, **FAST)
    assert peer.stats["stray_items"] == copies       # the peer answered each with MISSION_ACK(ERROR)
    assert compare_missions(mission, stored) == []
    assert "MISSION_ACK(MAV_MISSION_ERROR)" in caplog.text


def test_stray_acks_before_the_count_and_between_items(linked, caplog):
    stray = {"count": ((ERROR, 0), (CANCELLED, 0), (DENIED, FENCE), (UNSUPPORTED, FENCE)),
             2: ((ERROR, 0),), 4: ((ERROR, 0), (ERROR, 0)), 6: ((0, 0), (13, 0))}
    peer, link = linked(stray_acks=dict(stray))
    mission = make_mission(6)
    with caplog.at_level(logging.DEBUG, logger="loiterpath.link.mission"):
        res = upload(link, mission, **FAST)        # the verifying download meets them all
    assert res.verified
    assert peer.stats["stray_acks_sent"] == 9
    assert "mission_type 1" in caplog.text           # another mission type's ACK: logged, ignored


@pytest.mark.parametrize("code", [DENIED, UNSUPPORTED])
def test_outright_refusal_of_the_download_is_reported_at_once(linked, code):
    peer, link = linked(refuse_download=code)
    t0 = time.monotonic()
    with pytest.raises(Rejected) as ei:
        download(link)
    assert ei.value.code == code and "download refused" in str(ei.value)
    assert time.monotonic() - t0 < 1.0


@pytest.mark.parametrize("code,kw", [(ERROR, dict()), (ERROR, FAST), (CANCELLED, FAST),
                                     (ERROR, dict(timeout_s=0.3, item_timeout_s=0.1, retries=0))])
def test_a_vehicle_answering_every_request_list_with_an_error_still_fails(linked, code, kw):
    """(ArduPilot never answers MISSION_REQUEST_LIST so; another vehicle might: still a failure, within
    the spec's budget.)"""
    peer, link = linked(refuse_download=code)
    t0 = time.monotonic()
    with pytest.raises(Rejected) as ei:
        download(link, **kw)
    assert ei.value.code == code and "download refused" in str(ei.value)
    assert time.monotonic() - t0 < kw.get("timeout_s", 1.5) * (kw.get("retries", 5) + 1) + 0.5


@pytest.mark.parametrize("kw", [dict(), FAST])
def test_a_vehicle_refusing_one_item_still_fails(linked, kw):
    peer, link = linked()
    assert upload(link, make_mission(6), **FAST).verified
    peer.cfg.refuse_item = (3, ERROR)
    t0 = time.monotonic()
    with pytest.raises(Rejected) as ei:
        download(link, **kw)
    assert ei.value.code == ERROR and "item 3" in str(ei.value)
    assert time.monotonic() - t0 < 3.0               # answered at once, every time: no need to wait it out


def test_a_refused_verification_is_not_a_success(linked):
    peer, link = linked(refuse_item=(4, ERROR))
    mission = make_mission(6)
    with pytest.raises(Rejected) as ei:
        upload(link, mission, **FAST)
    assert "could not be verified" in str(ei.value) and ei.value.code == ERROR
    assert ei.value.mission_may_be_partial


def test_an_error_then_silence_times_out(linked):
    peer, link = linked(stray_acks={"count": ((ERROR, 0),)})
    peer.quiet_mission = True                        # one ERROR, then no answer at all
    with pytest.raises(Timeout) as ei:
        download(link, **FAST)
    assert "MISSION_REQUEST_LIST" in str(ei.value) and "MAV_MISSION_ERROR" in str(ei.value)


def test_an_error_then_silence_mid_download_times_out(linked):
    peer, link = linked()
    assert upload(link, make_mission(6), **FAST).verified
    peer.cfg.stray_acks, peer.cfg.refuse_item = {3: ((ERROR, 0),)}, (3, None)  # one ERROR, then silence
    t0 = time.monotonic()
    with pytest.raises(Timeout) as ei:
        download(link, **FAST)
    assert "item 3" in str(ei.value) and "MAV_MISSION_ERROR" in str(ei.value)
    assert time.monotonic() - t0 < 0.3 * 3 * 2 + 1.0
