"""Link fault matrix: a 100-item mission uploaded through a fault-injecting relay to the simulator.

For every cell the upload must end verified-equal on the vehicle (the simulator's store is read
directly and compared) or fail with an OperationError, within a wall-clock bound; a reported success
with a wrong or partial mission is never acceptable. The cells that must succeed every time are
asserted to succeed where a random failure is negligible (< 1e-4); the 20 % target is tested
deterministically by ``test_verification_survives_a_burst_of_six_losses`` (see its xfail reason) and
measured by ``benchmarks/bench_faults.py``.

Speedup: the simulator's mission-protocol timers (re-request 1 s, cancel 8 s, as ArduPlane) run in
simulated time, so the loss cells use speedup 4 (vehicle re-requests every 0.25 s wall) to keep the
suite short; the outage cells run at speedup 1 so the vehicle's 8 s cancel is real. The client's
timers are wall time in every case.
"""

from __future__ import annotations

import struct

import pytest

from loiterpath.errors import OperationError
from loiterpath.testing import FaultProfile
from loiterpath.testing.faults import CELLS, run_upload

FAST = 4.0
# probability that a cell's upload fails at random is negligible: assert success
ASSERT_SUCCESS = {"loss 0%", "loss 5%", "duplicate 5%", "reorder 10%", "outage 3 s mid-upload"}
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


def test_verification_survives_five_lost_replies():
    """Five consecutive losses of one item's reply are within the client's retries: verified."""
    r = run_upload("loss 0%", seed=1, speedup=FAST, drop=DropItemReplies(40, 5))
    assert r.ok, r.describe()
    assert r.relay.dropped == 5


@pytest.mark.xfail(strict=True, reason=(
    "loiterpath.link.mission.download gives up on one item after retries+1 = 6 requests 0.25 s apart "
    "(1.5 s), however much the rest of the link works; a 100-item upload then reports Timeout "
    "('upload could not be verified ... item 40') although the vehicle stored it correctly. At 20 % "
    "loss each way a request/reply round trip fails with p = 0.36, so 6 in a row happen with "
    "p = 0.36**6 = 0.2 % per item, about 20 % per 100-item verification (target: 100 % success up "
    "to 20 % loss). Suggested: a stall budget like the upload's (timeout_s * (retries + 1) without "
    "progress), not a per-item retry count."))
def test_verification_survives_a_burst_of_six_losses():
    r = run_upload("loss 0%", seed=1, speedup=FAST, drop=DropItemReplies(40, 6))
    assert r.outcome != "WRONG"
    assert r.ok, r.describe()


@pytest.mark.xfail(strict=True, reason=(
    "loiterpath.link.mission.upload: a 3 s outage during the verification download fails the upload "
    "(Timeout after 1.5 s on one item, download's per-item retry budget) although the same outage "
    "during the item transfer is survived (9 s stall budget) and the vehicle holds the right mission."))
def test_outage_during_verification_is_survived():
    r = run_upload("outage 3 s mid-upload", seed=1, speedup=1.0, outage_phase="verifying (download)")
    assert r.outage_started_at is not None
    assert r.outcome != "WRONG"
    assert r.ok, r.describe()


def test_outage_longer_than_the_vehicle_timeout_fails_clearly():
    """A 12 s outage mid-upload (ArduPlane cancels after 8 s): a clear error, never a success."""
    r = run_upload("outage 3 s mid-upload", seed=2, speedup=1.0, outage_s=12.0, bound_s=60.0)
    print(r.describe())
    assert r.outcome == "error", r.describe()
    assert r.error.mission_may_be_partial is True
    assert not r.stored_matches            # ArduPilot-like store: truncated/partial, and we were told


def test_relay_profile_and_drop_predicate_are_validated():
    with pytest.raises(ValueError, match="loss"):
        FaultProfile(loss=1.5)
    with pytest.raises(ValueError, match="delay_s"):
        FaultProfile(delay_s=-1)
