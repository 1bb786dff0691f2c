"""Hostile MAVLink input to the simulator: it keeps running and keeps serving a well-behaved client.

Sent over UDP (loopback) to a running simulator: random datagrams, MAVLink-looking junk, frames with
bad CRCs, valid frames with random header sequence numbers, MAVLink 1 frames, oversized datagrams,
mission-protocol messages with out-of-range fields (huge counts, seq 65535, unknown frames and
commands, NaN/inf params, impossible coordinates), garbage MISSION_ITEM_INT and commands with NaN
parameters, from many source ports at once. Afterwards, and while junk keeps arriving, the project's
own client (loiterpath.link) connects, hears heartbeats and uploads a mission that is verified and
really stored. Plus a hypothesis fuzz of the mission protocol state machine itself (no sockets).

SETUP_SIGNING is not sent: a valid one installs a key (as on ArduPilot), which locks out every
unsigned client by design.
"""

from __future__ import annotations

import math
import random
import socket
import struct
import threading
import time
from types import SimpleNamespace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav2

from loiterpath.link import compare_missions, connect, upload
from loiterpath.sim import start_simulator
from loiterpath.sim.mission_store import MissionStore
from loiterpath.sim.server import SimServer
from loiterpath.testing.faults import HOME, stored_mission, waypoint_mission

NAN, INF = math.nan, math.inf
BAD_FLOATS = [NAN, INF, -INF, 1e38, -1e38, 3.4e38, 0.0, -0.0, 1e-45]


def _frame(msgid: int, payload: bytes, *, seq: int, sysid: int, compid: int, v1: bool = False,
           bad_crc: bool = False) -> bytes:
    """A MAVLink frame around arbitrary payload bytes (the CRC right unless ``bad_crc``)."""
    extra = mav2.mavlink_map[msgid].crc_extra
    if v1:
        hdr = bytes([0xFE, len(payload), seq & 0xFF, sysid, compid, msgid & 0xFF])
    else:
        hdr = bytes([0xFD, len(payload), 0, 0, seq & 0xFF, sysid, compid]) + msgid.to_bytes(3, "little")
    crc = mav2.x25crc(hdr[1:] + payload)
    crc.accumulate(bytes([extra]))
    value = crc.crc ^ (0x5A5A if bad_crc else 0)
    return hdr + payload + struct.pack("<H", value)


def _packed(msg, rng: random.Random, sysid: int) -> bytes:
    enc = mav2.MAVLink(None, srcSystem=sysid, srcComponent=rng.randrange(256))
    enc.seq = rng.randrange(256)                  # any header sequence number
    return msg.pack(enc)


def _bad_mission_messages(rng: random.Random):
    f = lambda: rng.choice(BAD_FLOATS) if rng.random() < 0.6 else rng.uniform(-1e6, 1e6)  # noqa: E731
    i32 = lambda: rng.choice([-2**31, 2**31 - 1, 0, 900_000_001, -1_800_000_001, rng.randrange(-2**31, 2**31)])  # noqa: E731
    tgt = lambda: rng.choice([0, 1, 1, 1, 2, 255])  # noqa: E731
    mt = lambda: rng.choice([0, 0, 0, 1, 2, 3, 255])  # noqa: E731
    seq = lambda: rng.choice([0, 1, 2, 99, 650, 651, 65535, rng.randrange(65536)])  # noqa: E731
    yield mav2.MAVLink_mission_count_message(tgt(), tgt(), rng.choice([0, 1, 650, 651, 65535]), mt())
    yield mav2.MAVLink_mission_item_int_message(tgt(), tgt(), seq(), rng.randrange(256), rng.randrange(65536),
                                                rng.randrange(256), rng.randrange(256), f(), f(), f(), f(),
                                                i32(), i32(), f(), mt())
    yield mav2.MAVLink_mission_item_message(tgt(), tgt(), seq(), rng.randrange(256), rng.choice([16, 18, 0, 65535]),
                                            rng.randrange(256), 1, f(), f(), f(), f(), f(), f(), f(), mt())
    yield mav2.MAVLink_mission_request_int_message(tgt(), tgt(), seq(), mt())
    yield mav2.MAVLink_mission_request_message(tgt(), tgt(), seq(), mt())
    yield mav2.MAVLink_mission_request_list_message(tgt(), tgt(), mt())
    yield mav2.MAVLink_mission_set_current_message(tgt(), tgt(), seq())
    yield mav2.MAVLink_mission_write_partial_list_message(tgt(), tgt(), rng.randrange(-32768, 32768),
                                                          rng.randrange(-32768, 32768), mt())
    yield mav2.MAVLink_mission_ack_message(tgt(), tgt(), rng.randrange(256), mt())
    cmd = rng.choice([11, 20, 21, 176, 178, 179, 183, 192, 224, 300, 400, 410, 511, 512, 519, 520, 65535])
    yield mav2.MAVLink_command_long_message(tgt(), tgt(), cmd, rng.randrange(256), f(), f(), f(), f(), f(), f(), f())
    yield mav2.MAVLink_command_int_message(tgt(), tgt(), rng.randrange(256), cmd, rng.randrange(256),
                                           rng.randrange(256), f(), f(), f(), f(), i32(), i32(), f())
    yield mav2.MAVLink_set_mode_message(tgt(), rng.randrange(256), rng.choice([0, 2**32 - 1, 10, 255, 256]))
    yield mav2.MAVLink_param_set_message(tgt(), tgt(), rng.choice([b"WP_LOITER_RAD", b"\xff" * 16, b"", b"X" * 16]),
                                         f(), rng.randrange(256))
    yield mav2.MAVLink_param_request_read_message(tgt(), tgt(), rng.choice([b"\xff\xfe", b"NAVL1_PERIOD", b""]),
                                                  rng.randrange(-32768, 32768))


def hostile_datagrams(seed: int, n: int, *, mission: bool = True) -> list[bytes]:
    """``n`` datagrams of every kind listed in the module docstring (``mission=False``: nothing that
    a real GCS could use to change the stored mission, for sending while a good client uploads)."""
    rng = random.Random(seed)
    out: list[bytes] = []
    ids = list(mav2.mavlink_map)
    while len(out) < n:
        kind = rng.randrange(9)
        sysid = rng.choice([1, 2, 200, 254, 0])       # never 255/190, the good client's identity
        if kind == 0:
            out.append(rng.randbytes(rng.randrange(1, 300)))
        elif kind == 1:                                 # MAVLink-looking junk, impossible lengths
            out.append(bytes([rng.choice([0xFD, 0xFE]), rng.randrange(256)]) +
                       rng.randbytes(rng.randrange(0, 40)))
        elif kind == 2:                                 # any message id, random payload, right or wrong CRC
            msgid = rng.choice(ids)
            if msgid == mav2.MAVLINK_MSG_ID_SETUP_SIGNING:
                continue
            if not mission and mav2.mavlink_map[msgid].msgname.startswith("MISSION_"):
                continue
            size = mav2.mavlink_map[msgid].unpacker.size
            payload = rng.randbytes(rng.randrange(0, size + 1))
            out.append(_frame(msgid, payload, seq=rng.randrange(256), sysid=sysid, compid=rng.randrange(256),
                              v1=rng.random() < 0.2 and msgid < 256, bad_crc=rng.random() < 0.4))
        elif kind == 3 and mission:                     # mission/command messages with bad fields
            out.extend(_packed(m, rng, sysid) for m in _bad_mission_messages(rng))
        elif kind == 4:                                 # several frames in one datagram, one cut short
            a = _frame(0, bytes(9), seq=1, sysid=sysid, compid=1)
            out.append(a * rng.randrange(1, 5) + a[: rng.randrange(1, len(a))])
        elif kind == 5:                                 # oversized datagram
            out.append(b"\xfd" + rng.randbytes(rng.choice([2000, 30000])))
        elif kind == 6:                                 # telemetry flood request with absurd intervals
            for mid in (0, 1, 24, 30, 33, 42, 74, 2, 62, 999, 2**24):
                m = mav2.MAVLink_command_long_message(1, 1, 511, 0, mid, rng.choice([-5, 0, 1, 2**31, NAN]),
                                                      rng.choice([0, 1, 2, NAN]), 0, 0, 0, 0)
                out.append(_packed(m, rng, sysid))
        elif kind == 7 and mission:                     # garbage MISSION_ITEM_INT aimed at the vehicle
            payload = bytearray(rng.randbytes(38))
            payload[32:34] = b"\x01\x01"
            out.append(_frame(mav2.MAVLINK_MSG_ID_MISSION_ITEM_INT, bytes(payload), seq=rng.randrange(256),
                              sysid=sysid, compid=rng.randrange(256)))
        elif kind == 8:                                 # empty datagram
            out.append(b"")
    return out[:n]


def _blast(port: int, datagrams, n_sockets: int, stop: threading.Event | None = None, pace_s: float = 0.0):
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n_sockets)]
    try:
        for k, d in enumerate(datagrams):
            if stop is not None and stop.is_set():
                return
            try:
                socks[k % n_sockets].sendto(d, ("127.0.0.1", port))
            except OSError:                              # e.g. too long for the loopback MTU
                pass
            if pace_s:
                time.sleep(pace_s)
    finally:
        for s in socks:
            s.close()


def _good_client_uploads(sim, n_waypoints: int):
    mission = waypoint_mission(n_waypoints)
    with connect(sim.connection_string, timeout_s=5) as link:
        hb = link.recv_match("HEARTBEAT", 3.0)
        assert hb is not None, "no heartbeat for the well-behaved client"
        res = upload(link, mission)
        assert res.verified
    diffs = compare_missions(mission, stored_mission(sim))
    assert not diffs, diffs


def test_simulator_survives_hostile_udp_and_keeps_serving():
    with start_simulator(speedup=4.0, home=HOME) as sim:
        _blast(sim.port, hostile_datagrams(1, 3000), n_sockets=40)   # more sources than its link table
        time.sleep(0.3)
        assert sim.server.running and sim.server.error is None
        stats = dict(sim.server.stats)
        assert stats["bad_data"] > 0 and stats["received"] > 0
        # a hostile MISSION_COUNT may have opened an upload for another GCS: as on ArduPilot, every other
        # GCS is DENIED until it times out (8 s simulated), so wait for that (bounded)
        deadline = time.monotonic() + 10.0
        while sim.server.mission.receiving() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not sim.server.mission.receiving(), "a hostile upload never timed out"
        _good_client_uploads(sim, 5)
        # junk keeps coming (from other ports) while the client uploads a longer mission
        stop = threading.Event()
        t = threading.Thread(target=_blast, args=(sim.port, hostile_datagrams(2, 20000, mission=False), 8, stop,
                                                  0.0005), daemon=True)
        t.start()
        try:
            _good_client_uploads(sim, 30)
        finally:
            stop.set()
            t.join(5)
        assert sim.server.running and sim.server.error is None
        print("simulator stats after the hostile input:", sim.server.stats)
        assert sim.server.stats["handler_errors"] == 0, (
            "a message handler raised (the server caught it); see the log for which")


# ------------------------------------------------------------------------- the state machine alone
_NAMES = ["MISSION_COUNT", "MISSION_REQUEST_LIST", "MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ITEM",
          "MISSION_ITEM_INT", "MISSION_CLEAR_ALL", "MISSION_WRITE_PARTIAL_LIST", "MISSION_ACK", "HEARTBEAT"]
_u8 = st.integers(0, 255)
_u16 = st.integers(0, 65535)
_i16 = st.integers(-32768, 32767)
_i32 = st.integers(-2**31, 2**31 - 1) | st.sampled_from([0, 900_000_000, -1_800_000_000, 473_977_420])
_f = st.floats(width=32) | st.sampled_from([0.0, 1.0, 16.0, 100.0])

_message = st.builds(
    lambda name, **kw: (name, SimpleNamespace(**kw)),
    st.sampled_from(_NAMES),
    count=st.sampled_from([0, 1, 2, 3, 650, 651, 65535]) | _u16, seq=st.sampled_from([0, 1, 2, 3]) | _u16,
    frame=st.sampled_from([0, 3, 6, 10, 11]) | _u8, command=st.sampled_from([16, 17, 18, 19, 177, 0]) | _u16,
    current=st.sampled_from([0, 1]) | _u8, autocontinue=_u8, param1=_f, param2=_f, param3=_f, param4=_f,
    x=_i32, y=_i32, z=_f, mission_type=st.sampled_from([0, 0, 1, 2]) | _u8, start_index=_i16, end_index=_i16,
    type=_u8, target_system=st.sampled_from([0, 1]), target_component=st.sampled_from([0, 1]),
)


@settings(max_examples=80, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.lists(st.tuples(st.sampled_from([(255, 190), (254, 1)]), _message, st.floats(0.0, 3.0)),
                max_size=40))
def test_mission_protocol_state_machine_never_raises_and_outputs_are_sendable(script):
    store = MissionStore(lambda: HOME, capacity=20)
    enc = mav2.MAVLink(None, srcSystem=1, srcComponent=1)
    now = 0.0
    for (sysid, compid), (name, msg), dt in script:
        now += dt
        outs = store.handle(f"link{sysid}", name, msg, sysid, compid, now) + store.update(now)
        for o in outs:
            if o.name == "STATUSTEXT":
                assert isinstance(o.fields["text"], str)
                continue
            packed = SimServer._mission_msg(o)
            assert packed is not None, o
            packed.pack(enc)                       # every reply is a valid MAVLink message
        assert 1 <= store.count() or store.count() == 0
        assert store.count() <= store.capacity
        items = store.items()
        assert items and items[0].command == 16     # item 0 always reads as home
        for it in items:
            assert math.isfinite(it.lat_deg) and math.isfinite(it.lon_deg)
            assert abs(it.lat_deg) <= 90 and abs(it.lon_deg) <= 180
