"""Garbage, hostile fields, several clients (UDP and TCP), many servers at once, and MAVLink 2 signing."""

from __future__ import annotations

import math
import os
import random
import socket
import struct
import time

import pytest
from _server_support import HOME, command, connect, download, drain, item_int, start_stub, upload, wait_for
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

from loiterpath.errors import InputError
from loiterpath.sim import start_simulator
from loiterpath.sim.server import SigningVerifier

MAVLINK = mavutil.mavlink
LAT, LON = 47.40, 8.55


def raw_frame(msgid: int, payload: bytes, *, seq: int = 0, sysid: int = 200, compid: int = 1) -> bytes:
    """A MAVLink 2 frame with a correct CRC around any payload bytes (so the fields decode to anything)."""
    cls = mav2.mavlink_map[msgid]
    payload = payload[:cls.unpacker.size]
    hdr = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, seq & 0xFF, sysid, compid, msgid & 0xFFFF, msgid >> 16)
    crc = mav2.x25crc(hdr[1:] + payload)
    crc.accumulate(struct.pack("B", cls.crc_extra))
    return hdr + payload + struct.pack("<H", crc.crc)


def hostile_frames(rng: random.Random) -> list[bytes]:
    frames = []
    ids = [mav2.MAVLINK_MSG_ID_MISSION_COUNT, mav2.MAVLINK_MSG_ID_MISSION_ITEM_INT, mav2.MAVLINK_MSG_ID_MISSION_ITEM,
           mav2.MAVLINK_MSG_ID_MISSION_REQUEST, mav2.MAVLINK_MSG_ID_MISSION_REQUEST_INT,
           mav2.MAVLINK_MSG_ID_MISSION_REQUEST_LIST, mav2.MAVLINK_MSG_ID_MISSION_SET_CURRENT,
           mav2.MAVLINK_MSG_ID_MISSION_CLEAR_ALL, mav2.MAVLINK_MSG_ID_MISSION_WRITE_PARTIAL_LIST,
           mav2.MAVLINK_MSG_ID_COMMAND_LONG, mav2.MAVLINK_MSG_ID_COMMAND_INT, mav2.MAVLINK_MSG_ID_SET_MODE,
           mav2.MAVLINK_MSG_ID_PARAM_SET, mav2.MAVLINK_MSG_ID_PARAM_REQUEST_READ,
           mav2.MAVLINK_MSG_ID_PARAM_REQUEST_LIST, mav2.MAVLINK_MSG_ID_HEARTBEAT]
    # (SETUP_SIGNING is left out: a valid one installs a key, as on ArduPilot; see test_setup_signing_at_runtime)
    for i in range(600):
        msgid = rng.choice(ids)
        size = mav2.mavlink_map[msgid].unpacker.size
        payload = bytearray(rng.getrandbits(8) for _ in range(size))
        if rng.random() < 0.7 and size >= 2:
            payload[-2] = 1 if rng.random() < 0.5 else 0        # often aim at our sysid/compid
            payload[-1] = rng.choice([0, 1])
        frame = raw_frame(msgid, bytes(payload), seq=rng.randrange(256))
        if rng.random() < 0.8:                       # aim most of them at the simulator (sysid 1, compid 1)
            msg = mav2.MAVLink(None).decode(bytearray(frame))
            for name in ("target_system", "target_component"):
                if hasattr(msg, name):
                    setattr(msg, name, rng.choice([0, 1]))
            if msgid in (mav2.MAVLINK_MSG_ID_MISSION_COUNT, mav2.MAVLINK_MSG_ID_MISSION_ITEM_INT) and rng.random() < 0.5:
                msg.mission_type = rng.choice([0, 1, 2, 3, 255])
                if hasattr(msg, "count"):
                    msg.count = rng.choice([0, 1, 2, 5, 651, 65535])
            frame = msg.pack(mav2.MAVLink(None, 200, 1))
        frames.append(frame)
    # commands we handle, with NaN / inf / huge params
    for cmd in (400, 176, 300, 224, 511, 512, 192, 520, 410):
        for bad in (math.nan, math.inf, -math.inf, 1e30, -1.0):
            msg = mav2.MAVLink_command_long_message(1, 1, cmd, 0, bad, bad, bad, bad, bad, bad, bad)
            frames.append(msg.pack(mav2.MAVLink(None, 200, 1)))
    return frames


def assert_still_serves(sim, items=3):
    m = connect(sim.connection_string, sysid=240)
    try:
        mission = [item_int(i, 16, LAT, LON, 100.0 + i) for i in range(items)]
        assert upload(m, mission).type == 0
        got = download(m)
        assert [g.z for g in got[1:]] == [101.0 + i for i in range(items - 1)]
    finally:
        m.close()


def test_garbage_and_hostile_fields_do_not_stop_the_server():
    with start_stub(speedup=50.0) as sim:
        good = connect(sim.connection_string, sysid=250)
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            port = sim.port
            rng = random.Random(1234)
            for _ in range(200):
                raw.sendto(os.urandom(rng.randrange(1, 300)), ("127.0.0.1", port))
            raw.sendto(b"\xfd\xff" + os.urandom(20), ("127.0.0.1", port))         # truncated frame
            raw.sendto(b"\xfe\x09" + os.urandom(5), ("127.0.0.1", port))          # truncated MAVLink 1
            for f in hostile_frames(rng):
                raw.sendto(f, ("127.0.0.1", port))
            # random bytes interleaved with a real packet in one datagram still yield the packet
            hb = mav2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav2.MAVLink(None, 201, 1))
            raw.sendto(os.urandom(17) + hb + os.urandom(9), ("127.0.0.1", port))
            time.sleep(0.2)
            assert sim.server.running and sim.server.error is None
            assert sim.server.stats["bad_data"] > 0
            # the first client is still served, and a new one can do a full mission round trip
            drain(good)
            assert wait_for(good, "HEARTBEAT") is not None
            with sim.lock:    # the hostile SET_MODE/arm frames may have changed things; reset
                sim.vehicle.mode = 0
                sim.vehicle.armed = False
            assert_still_serves(sim)
        finally:
            raw.close()
            good.close()


def test_wrong_target_is_ignored():
    with start_stub() as sim:
        m = connect(sim.connection_string)
        try:
            m.mav.command_long_send(42, 1, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            m.mav.command_long_send(1, 77, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            assert command(m, MAVLINK.MAV_CMD_REQUEST_MESSAGE, 0).result == 0     # ordering fence
            with sim.lock:
                assert not sim.vehicle.armed
            assert sim.server.stats["ignored"] >= 2
        finally:
            m.close()


def test_tcp_several_clients_and_abrupt_disconnect():
    with start_stub(listen="tcp:127.0.0.1:0", speedup=50.0) as sim:
        assert sim.connection_string.startswith("tcp:127.0.0.1:")
        a = connect(sim.connection_string, sysid=250)
        b = connect(sim.connection_string, sysid=251)
        rogue = socket.create_connection(("127.0.0.1", sim.port))
        try:
            rogue.sendall(os.urandom(5000) + b"\xfd\x10")
            rogue.close()                                    # vanishes mid-packet
            assert upload(a, [item_int(i, 16, LAT, LON, 50.0 + i) for i in range(3)]).type == 0
            got = download(b)
            assert [g.z for g in got[1:]] == [51.0, 52.0]
            assert command(b, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
            assert wait_for(a, "HEARTBEAT", lambda h: h.base_mode & MAVLINK.MAV_MODE_FLAG_SAFETY_ARMED) is not None
        finally:
            a.close()
            b.close()


def test_udp_and_tcp_endpoints_on_one_simulator():
    with start_stub(listen=["udpin:127.0.0.1:0", "tcp:127.0.0.1:0"]) as sim:
        udp_cs, tcp_cs = sim.connection_strings
        assert udp_cs.startswith("udpout:") and tcp_cs.startswith("tcp:")
        u, t = connect(udp_cs), connect(tcp_cs, sysid=251)
        try:
            assert upload(u, [item_int(i, 16, LAT, LON, 70.0) for i in range(2)]).type == 0
            assert len(download(t)) == 2
        finally:
            u.close()
            t.close()


def test_many_servers_in_parallel():
    sims = [start_stub(listen="udpin:127.0.0.1:0" if i % 2 else "tcp:127.0.0.1:0", speedup=30.0) for i in range(6)]
    clients = []
    try:
        assert len({s.port for s in sims}) == 6
        clients = [connect(s.connection_string) for s in sims]
        for i, m in enumerate(clients):
            assert upload(m, [item_int(j, 16, LAT, LON, 10.0 * i + j) for j in range(i + 2)]).type == 0
        for i, m in enumerate(clients):
            got = download(m)
            assert len(got) == i + 2 and got[-1].z == 10.0 * i + i + 1
    finally:
        for m in clients:
            m.close()
        for s in sims:
            s.stop()
    assert not any(s.server.running for s in sims)


def test_listen_must_be_loopback():
    with pytest.raises(InputError):
        start_stub(listen="udpin:0.0.0.0:14550")
    with pytest.raises(InputError):
        start_stub(listen="serial:/dev/ttyS0:57600")
    with pytest.raises(InputError):
        start_simulator(home=(91.0, 0.0, 0.0), vehicle=object())


# ---------------------------------------------------------------------------------------- signing
KEY = bytes(range(32))


def test_signing_required_unsigned_rejected_signed_accepted_replay_rejected():
    with start_stub(require_signing_key=KEY, speedup=50.0) as sim:
        # unsigned client: nothing it sends is accepted, and it gets no telemetry
        plain = mavutil.mavlink_connection(sim.connection_string, source_system=250, source_component=190)
        try:
            for _ in range(5):
                plain.mav.heartbeat_send(6, 8, 0, 0, 0)
                plain.mav.command_long_send(1, 1, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            assert plain.recv_match(type=["HEARTBEAT", "COMMAND_ACK"], blocking=True, timeout=1.0) is None
            with sim.lock:
                assert not sim.vehicle.armed
        finally:
            plain.close()
        assert sim.server.stats["rejected_signing"] >= 10

        # wrong key: rejected the same way
        wrong = connect_or_none(sim.connection_string, key=bytes(32 * [7]))
        assert wrong is None

        # right key: served, and the server's replies are signed with it
        m = connect(sim.connection_string, signing_key=KEY, sysid=252)
        try:
            hb = wait_for(m, "HEARTBEAT")
            assert hb._signed
            ack = command(m, MAVLINK.MAV_CMD_DO_SET_MODE, MAVLINK.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 15)
            assert ack.result == 0 and ack._signed
            # capture one signed packet's bytes, use it, change the mode, then replay it
            guided = m.mav.command_long_encode(1, 1, MAVLINK.MAV_CMD_DO_SET_MODE, 0,
                                               MAVLINK.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 12, 0, 0, 0, 0, 0)
            buf = guided.pack(m.mav)
            m.mav.seq = (m.mav.seq + 1) % 256
            m.write(buf)
            assert wait_for(m, "HEARTBEAT", lambda h: h.custom_mode == 12) is not None
            assert command(m, MAVLINK.MAV_CMD_DO_SET_MODE, MAVLINK.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 11).result == 0
            before = sim.server.stats["rejected_signing"]
            m.write(buf)                                                   # replay from the same client
            other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            other.sendto(buf, ("127.0.0.1", sim.port))                     # and from another address
            other.close()
            assert command(m, MAVLINK.MAV_CMD_REQUEST_MESSAGE, 0).result == 0  # ordering fence
            with sim.lock:
                assert sim.vehicle.mode == 11
            assert sim.server.stats["rejected_signing"] >= before + 2
        finally:
            m.close()


def connect_or_none(cs, key):
    m = mavutil.mavlink_connection(cs, source_system=251, source_component=190)
    m.setup_signing(key, sign_outgoing=True)
    try:
        for _ in range(6):
            m.mav.heartbeat_send(6, 8, 0, 0, 0)
            if m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.25) is not None:
                return m
        return None
    finally:
        m.close()


def _signed(msg, key, ts, link_id=0, sysid=250):
    enc = mav2.MAVLink(None, sysid, 190)
    enc.signing.secret_key, enc.signing.sign_outgoing = key, True
    enc.signing.timestamp, enc.signing.link_id = ts, link_id
    return msg.pack(enc)


def test_verifier_rules_and_no_lockout_by_forgery():
    v = SigningVerifier(KEY, now_unix=1_700_000_000)
    now = v.timestamp
    hb = mav2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
    assert v.check(hb.pack(mav2.MAVLink(None, 250, 190)))[0] is False              # unsigned
    assert v.check(_signed(hb, bytes(32), now))[0] is False                         # wrong key
    assert v.check(_signed(hb, KEY, now - 61 * 100_000))[0] is False                # stale new stream
    good = _signed(hb, KEY, now + 5)
    assert v.check(good) == (True, "ok")
    assert v.check(good)[0] is False                                                # replay
    # a forged frame with a huge timestamp (bad signature) must not lock the real sender out
    forged = bytearray(_signed(hb, KEY, 2**48 - 1))
    forged[-1] ^= 0xFF
    assert v.check(bytes(forged))[0] is False
    assert v.check(_signed(hb, KEY, now + 6)) == (True, "ok")


def test_pymavlink_receiving_side_really_rejects():
    """pymavlink's own receiving-side signing rejects unsigned packets and replays (what the server
    could have used); it records the timestamp before checking the signature, hence SigningVerifier."""
    rx = mav2.MAVLink(None)
    rx.signing.secret_key = KEY
    hb = mav2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
    with pytest.raises(mav2.MAVError):
        rx.decode(bytearray(hb.pack(mav2.MAVLink(None, 250, 190))))
    good = _signed(hb, KEY, 10_000)
    assert rx.decode(bytearray(good))._signed
    with pytest.raises(mav2.MAVError):
        rx.decode(bytearray(good))                                                  # replay
    forged = bytearray(_signed(hb, KEY, 2**47))
    forged[-1] ^= 0xFF
    with pytest.raises(mav2.MAVError):
        rx.decode(forged)
    with pytest.raises(mav2.MAVError):                                             # the lockout
        rx.decode(bytearray(_signed(hb, KEY, 10_001)))


def test_bad_signing_key_length():
    with pytest.raises(InputError):
        start_stub(require_signing_key=b"short")
    assert HOME[0] > 0


class _FailingVehicle:
    """Wraps the stand-in; its flight model raises after 2 sim seconds."""

    def __init__(self):
        from _server_support import StubVehicle

        self._v = StubVehicle()

    def __getattr__(self, name):
        return getattr(self._v, name)

    def step(self, dt_s):
        if self._v.time_s > 2.0:
            raise ValueError("math domain error (test)")
        return self._v.step(dt_s)


def test_flight_model_failure_is_reported_and_the_server_keeps_answering():
    with start_simulator(vehicle=_FailingVehicle(), speedup=20.0) as sim:
        m = connect(sim.connection_string)
        try:
            txt = wait_for(m, "STATUSTEXT", lambda t: "Simulator failure" in t.text)
            assert txt is not None and txt.severity == MAVLINK.MAV_SEVERITY_CRITICAL
            hb = wait_for(m, "HEARTBEAT", lambda h: h.system_status == MAVLINK.MAV_STATE_CRITICAL)
            assert hb is not None
            assert isinstance(sim.server.error, ValueError) and sim.server.running
            assert len(download(m)) == 1
        finally:
            m.close()


def test_setup_signing_at_runtime():
    with start_stub(speedup=50.0) as sim:
        m = connect(sim.connection_string)
        try:
            assert command(m, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
            m.mav.setup_signing_send(1, 1, list(KEY), 0)
            assert wait_for(m, "STATUSTEXT", lambda t: "armed" in t.text) is not None     # refused while armed
            assert command(m, MAVLINK.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == 0
            m.mav.setup_signing_send(1, 1, list(KEY), 0)
            drain(m)
            assert command(m, MAVLINK.MAV_CMD_REQUEST_MESSAGE, 0, timeout_s=1.5) is None   # unsigned: ignored now
            m.setup_signing(KEY, sign_outgoing=True)
            ack = command(m, MAVLINK.MAV_CMD_REQUEST_MESSAGE, 0)
            assert ack is not None and ack._signed
            m.mav.setup_signing_send(1, 1, [0] * 32, 0)                                   # all zeros: off
            m.disable_signing()
            assert wait_for(m, "HEARTBEAT", lambda h: not h._signed) is not None
            assert command(m, MAVLINK.MAV_CMD_REQUEST_MESSAGE, 0).result == 0
        finally:
            m.close()
