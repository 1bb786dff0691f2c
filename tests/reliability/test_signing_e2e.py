"""MAVLink 2 signing end to end: the client (loiterpath.link) against the simulator requiring a key.

An unsigned or wrongly signed upload or command is rejected (the client gets a clear
OperationError, the vehicle's mission and mode are unchanged); a signed one is accepted; replayed
packets (a captured signed packet sent again, or one with an old timestamp) are rejected; and the key
(hex or passphrase) never appears in logs or in the CLI's output.
"""

from __future__ import annotations

import hashlib
import logging
import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav2

from loiterpath.errors import OperationError
from loiterpath.link import LinkError, NoHeartbeat, connect, signing_key_bytes, upload
from loiterpath.link.command import command_long
from loiterpath.link.vehicle import set_mode
from loiterpath.sim import start_simulator
from loiterpath.testing import FaultProfile, FaultyRelay
from loiterpath.testing.faults import HOME, stored_mission, waypoint_mission
from loiterpath.link.mission import compare_missions

PASSPHRASE = "correct horse battery staple reliability"
KEY = signing_key_bytes(PASSPHRASE)
WRONG = hashlib.sha256(b"not the key").digest()
MODE_LOITER, MODE_CIRCLE, MODE_RTL = 12, 1, 11
SIGNING_EPOCH_UNIX = 1420070400


@pytest.fixture
def sim():
    with start_simulator(require_signing_key=KEY, speedup=4.0, home=HOME) as s:
        yield s


def _quick(link, mission):
    return upload(link, mission, timeout_s=0.4, item_timeout_s=0.2, retries=2)


def _mode(sim) -> int:
    with sim.lock:
        return int(sim.vehicle.mode)


def test_signed_upload_and_command_accepted(sim):
    mission = waypoint_mission(5)
    with connect(sim.connection_string, signing_key=KEY, timeout_s=5) as link:
        assert link.signed
        res = upload(link, mission)
        assert res.verified
        set_mode(link, "LOITER")
    assert not compare_missions(mission, stored_mission(sim))
    assert _mode(sim) == MODE_LOITER
    assert sim.server.stats["rejected_signing"] == 0


def test_unsigned_client_gets_a_clear_error_and_nothing_changes(sim):
    before = stored_mission(sim)
    mode = _mode(sim)
    t0 = time.monotonic()
    with pytest.raises(NoHeartbeat) as ei:
        connect(sim.connection_string, timeout_s=2)
    assert time.monotonic() - t0 < 5
    assert isinstance(ei.value, OperationError) and "HEARTBEAT" in str(ei.value)
    assert sim.server.stats["rejected_signing"] > 0
    assert stored_mission(sim) == before and _mode(sim) == mode


def test_wrong_key_client_gets_a_clear_error(sim):
    with pytest.raises(NoHeartbeat):
        connect(sim.connection_string, signing_key=WRONG, timeout_s=2)
    assert sim.server.stats["rejected_signing"] > 0


@pytest.mark.parametrize("how", ["unsigned", "wrong key"])
def test_upload_and_command_rejected_once_signing_breaks(sim, how):
    """A link that authenticated, then sends unsigned / wrongly signed packets: rejected, clear error."""
    good = waypoint_mission(4)
    with connect(sim.connection_string, signing_key=KEY, timeout_s=5) as link:
        assert upload(link, good).verified
        set_mode(link, "LOITER")
        rejected = sim.server.stats["rejected_signing"]
        signing = link.conn.mav.signing
        if how == "unsigned":
            signing.sign_outgoing = False
        else:
            signing.secret_key = WRONG       # also fails the vehicle's (correct) signatures on receipt
        t0 = time.monotonic()
        with pytest.raises(LinkError) as ei:
            _quick(link, waypoint_mission(9))
        assert time.monotonic() - t0 < 10
        assert isinstance(ei.value, OperationError) and str(ei.value)
        with pytest.raises(LinkError):
            command_long(link, mav2.MAV_CMD_DO_SET_MODE, (1, MODE_RTL), timeout_s=0.4, retries=1)
    assert sim.server.stats["rejected_signing"] > rejected
    assert not compare_missions(good, stored_mission(sim)), "the vehicle's mission changed"
    assert _mode(sim) == MODE_LOITER, "an unsigned/wrongly signed command changed the mode"


def _signed_packet(msg, key, *, timestamp, link_id=0, sysid=251, compid=190) -> bytes:
    enc = mav2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    enc.signing.secret_key = key
    enc.signing.sign_outgoing = True
    enc.signing.link_id = link_id
    enc.signing.timestamp = timestamp
    return msg.pack(enc)


def _now_ts() -> int:
    return int((time.time() - SIGNING_EPOCH_UNIX) * 100_000)


def _set_mode_msg(mode: int):
    return mav2.MAVLink_command_long_message(1, 1, mav2.MAV_CMD_DO_SET_MODE, 0, 1, mode, 0, 0, 0, 0, 0)


def _send_raw(sim, datagrams, wait_s=0.4):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for d in datagrams:
            s.sendto(d, ("127.0.0.1", sim.port))
        time.sleep(wait_s)
    finally:
        s.close()


def _wait_mode(sim, mode, timeout_s=2.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if _mode(sim) == mode:
            return True
        time.sleep(0.02)
    return False


def test_captured_signed_command_replayed_later_is_rejected(sim):
    """Capture the client's real signed COMMAND_LONG on the wire; replaying it later does nothing."""
    captured: list[bytes] = []

    def tap(datagram: bytes, upstream: bool) -> bool:
        if upstream and datagram[:1] == b"\xfd" and int.from_bytes(datagram[7:10], "little") == 76:
            captured.append(bytes(datagram))
        return False

    with FaultyRelay(("127.0.0.1", sim.port), FaultProfile(), drop=tap) as relay:
        with connect(relay.connection_string, signing_key=KEY, timeout_s=5) as link:
            set_mode(link, "LOITER")
            assert captured and captured[0][2] & 0x01, "the client's command was not signed"
            set_mode(link, "CIRCLE")
            assert _mode(sim) == MODE_CIRCLE
            rejected = sim.server.stats["rejected_signing"]
            first_loiter = captured[0]
            _send_raw(sim, [first_loiter, first_loiter])          # from another address, later
            assert not _wait_mode(sim, MODE_LOITER, 0.6), "a replayed signed command was obeyed"
            assert sim.server.stats["rejected_signing"] >= rejected + 2
            # the genuine client is not locked out by the replay attempt
            set_mode(link, "RTL")
            assert _mode(sim) == MODE_RTL


def test_old_timestamps_rejected_fresh_accepted(sim):
    rejected = sim.server.stats["rejected_signing"]
    # a new stream more than a minute behind the vehicle's signing clock
    stale = _signed_packet(_set_mode_msg(MODE_CIRCLE), KEY, timestamp=_now_ts() - 120 * 100_000, sysid=240)
    _send_raw(sim, [stale])
    assert not _wait_mode(sim, MODE_CIRCLE, 0.3)
    assert sim.server.stats["rejected_signing"] == rejected + 1
    # a fresh one on that stream works, then an older one on the same stream is a replay
    ts = _now_ts()
    _send_raw(sim, [_signed_packet(_set_mode_msg(MODE_CIRCLE), KEY, timestamp=ts, sysid=240)])
    assert _wait_mode(sim, MODE_CIRCLE)
    _send_raw(sim, [_signed_packet(_set_mode_msg(MODE_LOITER), KEY, timestamp=ts - 10, sysid=240)])
    assert not _wait_mode(sim, MODE_LOITER, 0.3)
    assert sim.server.stats["rejected_signing"] == rejected + 2
    # wrong key, fresh timestamp: rejected
    _send_raw(sim, [_signed_packet(_set_mode_msg(MODE_LOITER), WRONG, timestamp=_now_ts(), sysid=241)])
    assert not _wait_mode(sim, MODE_LOITER, 0.3)
    assert sim.server.stats["rejected_signing"] == rejected + 3


def _secrets() -> list[str]:
    return [PASSPHRASE, KEY.hex(), KEY.hex().upper(), repr(KEY)[2:-1], WRONG.hex()]


def _assert_no_secret(text: str, where: str) -> None:
    for s in _secrets():
        assert s not in text, f"a signing key appears in {where}"


def test_keys_never_logged_or_printed(sim, tmp_path, caplog, capsys, monkeypatch):
    from loiterpath.cli import main
    from loiterpath.files import write

    caplog.set_level(logging.DEBUG)
    path = tmp_path / "m.waypoints"
    write(waypoint_mission(3), path)
    cs = sim.connection_string
    # library: a signed session, a wrong key and a rejected unsigned attempt, all at DEBUG
    with connect(cs, signing_key=KEY, timeout_s=5) as link:
        upload(link, waypoint_mission(3))
        print(repr(link))
    with pytest.raises(NoHeartbeat) as ei:
        connect(cs, signing_key=WRONG, timeout_s=1)
    print(str(ei.value), repr(ei.value))
    # CLI: passphrase and hex on the command line and in the environment, success and failure, -vv
    assert main(["-vv", "upload", str(path), "--connect", cs, "--signing-key", PASSPHRASE]) == 0
    assert main(["-vv", "upload", str(path), "--connect", cs, "--signing-key", WRONG.hex(),
                 "--timeout", "1"]) == 1
    monkeypatch.setenv("LOITERPATH_SIGNING_KEY", KEY.hex())
    assert main(["-vv", "download", "--connect", cs, "-o", str(tmp_path / "back.waypoints")]) == 0
    assert main(["-vv", "upload", str(tmp_path / "missing.waypoints"), "--connect", cs]) == 2
    out = capsys.readouterr()
    _assert_no_secret(out.out, "stdout")
    _assert_no_secret(out.err, "stderr")
    _assert_no_secret(caplog.text, "the log")
    _assert_no_secret("\n".join(repr(r.args) for r in caplog.records), "log record arguments")
    assert "uploaded 4 item(s)" in out.out   # home + 3 waypoints
