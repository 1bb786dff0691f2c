"""Link fault matrix: a 100-item mission uploaded through a fault-injecting relay to the simulator.

For every cell the upload must end verified-equal on the vehicle (the simulator's store is read
directly and compared) or fail with an OperationError, within a wall-clock bound; a reported success
with a wrong or partial mission is never acceptable. Every cell up to 20 % loss (and duplication,
reordering, the 3 s outage) must succeed (the target); 30 % may fail, but only clearly. Bursts of
losses are tested deterministically with the relay's drop predicate; success rates and times are
measured by ``benchmarks/bench_faults.py``.

Speedup: the simulator's mission-protocol timers (re-request 1 s, cancel 8 s, as ArduPlane) run in
simulated time, so the loss cells use speedup 4 (vehicle re-requests every 0.25 s wall) to keep the
suite short; the 3 s outage cells run at speedup 1 so the vehicle's 8 s cancel is real. The client's
timers are wall time in every case.
"""

from __future__ import annotations

import struct

import pytest

from loiterpath.errors import OperationError
from loiterpath.testing import FaultProfile, FaultyRelay
from loiterpath.testing.faults import CELLS, MUST_SUCCEED, run_upload

FAST = 4.0
# the target: these cells must end verified (30 % loss may fail, clearly)
ASSERT_SUCCESS = set(MUST_SUCCEED)
BOUND_S = {"loss 20%": 150.0, "loss 30%": 150.0}


@pytest.mark.parametrize("cell", list(CELLS))
def test_upload_through_faults_is_verified_or_fails_clearly(cell):
    speedup = 1.0 if "outage" in cell else FAST
    bound = BOUND_S.get(cell, 90.0)
    r = run_upload(cell, seed=7, speedup=speedup, bound_s=bound)
    print(r.describe())
    assert r.outcome != "HANG", f"upload did not end within {bound:.0f} s: {r.describe()}"
    assert r.outcome != "CRASH", f"not an OperationError: {r.describe()}"
    assert r.outcome != "WRONG", f"reported success with a wrong mission: {r.describe()}"
    if r.outcome == "error":
        assert isinstance(r.error, OperationError)
        assert str(r.error), "the error says nothing"
        # the client must say what became of the mission (ArduPilot stores item by item)
        assert getattr(r.error, "mission_may_be_partial", None) is not None
    if "outage" in cell:
        assert r.outage_started_at is not None and r.outage_started_at >= 49
        assert r.relay.dropped > 0
    if cell in ASSERT_SUCCESS:
        assert r.ok, r.describe()
        assert r.stored_count == 100 and r.stored_matches


def _mission_item_int_seq(datagram: bytes):
    """seq of a MAVLink 2 MISSION_ITEM_INT (msgid 73) datagram, else None."""
    if len(datagram) < 10 + 30 or datagram[0] != 0xFD:
        return None
    if int.from_bytes(datagram[7:10], "little") != 73:
        return None
    return struct.unpack_from("<H", datagram, 10 + 28)[0]


class DropItemReplies:
    """Drop the first ``n`` vehicle -> client MISSION_ITEM_INT carrying ``seq`` (download replies)."""

    def __init__(self, seq: int, n: int):
        self.seq, self.left = seq, n

    def __call__(self, datagram: bytes, upstream: bool) -> bool:
        if upstream or self.left <= 0 or _mission_item_int_seq(datagram) != self.seq:
            return False
        self.left -= 1
        return True


@pytest.mark.parametrize("n", [5, 6, 20])
def test_verification_survives_a_burst_of_lost_replies(n):
    """n consecutive losses of one item's reply during the verifying download: still verified.

    (With the first client, 6 in a row failed the upload: at 20 % loss that is 0.36**6 per item, about
    20 % per 100-item verification; the client now re-sends sooner and keeps the 1.5 s give-up time.)
    """
    r = run_upload("loss 0%", seed=1, speedup=FAST, drop=DropItemReplies(40, n))
    assert r.ok, r.describe()
    assert r.relay.dropped == n


def test_outage_during_verification_is_survived():
    """A 3 s outage in the middle of the verifying download (the client's download now has the same 9 s
    stall budget as the upload; it used to give up after 1.5 s on one item)."""
    r = run_upload("outage 3 s mid-upload", seed=1, speedup=1.0, outage_phase="verifying (download)")
    assert r.outage_started_at is not None
    assert r.outcome != "WRONG"
    assert r.ok, r.describe()


def test_stray_item_ack_does_not_fail_the_verification():
    from loiterpath.link import connect, download, upload
    from loiterpath.link.mission import item_to_message
    from loiterpath.sim import start_simulator
    from loiterpath.testing.faults import HOME, waypoint_mission

    mission = waypoint_mission(5)
    with start_simulator(speedup=4.0, home=HOME) as sim, connect(sim.connection_string, timeout_s=5) as link:
        assert upload(link, mission).verified
        link.send(item_to_message(link, mission.items[5], 5))    # a late copy of the last item
        stored = download(link)
    assert len(stored.items) == len(mission.items)


def test_outage_longer_than_the_vehicle_timeout_fails_clearly():
    """An outage mid-upload longer than the vehicle's upload time-out (8 s simulated = 4 s wall at
    speedup 2; the outage lasts 6 s): a clear error flagging the mission as partial, never a success."""
    r = run_upload("outage 3 s mid-upload", seed=2, speedup=2.0, outage_s=6.0, bound_s=60.0)
    print(r.describe())
    assert r.outcome == "error", r.describe()
    assert r.error.mission_may_be_partial is True
    assert not r.stored_matches            # ArduPilot-like store: truncated/partial, and we were told


def test_relay_profile_validation_and_a_broken_drop_predicate():
    import socket

    with pytest.raises(ValueError, match="loss"):
        FaultProfile(loss=1.5)
    with pytest.raises(ValueError, match="delay_s"):
        FaultProfile(delay_s=-1)

    def broken(datagram, upstream):
        raise RuntimeError("a buggy test predicate")

    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    server.settimeout(2.0)
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        with FaultyRelay(server.getsockname(), FaultProfile(), drop=broken) as relay:
            client.sendto(b"hello", ("127.0.0.1", relay.port))
            assert server.recvfrom(100)[0] == b"hello"        # forwarded: the relay kept running
    finally:
        server.close()
        client.close()
