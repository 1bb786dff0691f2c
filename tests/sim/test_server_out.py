"""``--out udpout:HOST:PORT``: the simulator sends first, so a ground station that only listens
(QGroundControl on UDP 14550, MAVSDK on 14540) finds it; checked with a plain pymavlink ``udpin``."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest
from _server_support import wait_for

from pymavlink import mavutil

from loiterpath.cli import main
from loiterpath.errors import InputError
from loiterpath.sim import parse_out, start_simulator


def _listener():
    """A ground station that only listens (``udpin``) on a port the system picked."""
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190)
    return gcs, gcs.port.getsockname()[1]


def test_simulator_sends_first_and_answers_what_comes_back():
    gcs, port = _listener()
    try:
        with start_simulator(listen=[], out=[f"udpout:127.0.0.1:{port}"], speedup=20) as sim:
            assert sim.connection_strings == []
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=10)   # nothing sent by us yet
            assert hb is not None and hb.type == 1 and hb.autopilot == 3
            assert wait_for(gcs, "GLOBAL_POSITION_INT") is not None
            gcs.mav.param_request_read_send(1, 1, b"WP_LOITER_RAD", -1)        # replies reach the sim
            pv = wait_for(gcs, "PARAM_VALUE", lambda p: p.param_id == "WP_LOITER_RAD")
            assert pv is not None and pv.param_value == 80.0
    finally:
        gcs.close()


def test_several_outs_and_a_listen_together():
    a, pa = _listener()
    b, pb = _listener()
    try:
        with start_simulator(listen="tcp:127.0.0.1:0", out=[f"udpout:127.0.0.1:{pa}", f"udpout:127.0.0.1:{pb}"],
                             speedup=20) as sim:
            for gcs in (a, b):
                assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=10) is not None
            tcp = mavutil.mavlink_connection(sim.connection_string)
            try:
                assert tcp.recv_match(type="HEARTBEAT", blocking=True, timeout=10) is not None
            finally:
                tcp.close()
    finally:
        a.close()
        b.close()


def test_a_ground_station_started_later_still_finds_it():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()                    # nobody listens there yet: sends are refused for a while
    with start_simulator(listen=[], out=[f"udpout:127.0.0.1:{port}"], speedup=20) as sim:
        time.sleep(2.0)              # > 20 refused sends: the link must not be dropped for it
        gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
        try:
            assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=10) is not None
        finally:
            gcs.close()
        assert sim.server.running


@pytest.mark.parametrize("spec", ["udpin:127.0.0.1:14550", "udpout:127.0.0.1", "udpout:10.1.2.3:14550",
                                  "udpout:127.0.0.1:0", "udpout:127.0.0.1:x", "tcp:127.0.0.1:5760"])
def test_bad_out_addresses(spec, capsys):
    with pytest.raises(InputError):
        parse_out(spec)
    assert main(["sim", "--out", spec]) == 2
    err = capsys.readouterr().err
    assert "--out" in err or "udpout" in err or "loopback" in err


def test_cli_out_reaches_a_udpin_listener():
    gcs, port = _listener()
    proc = subprocess.Popen([sys.executable, "-m", "loiterpath", "sim", "--out", f"udpout:127.0.0.1:{port}",
                             "--speedup", "10"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        line = proc.stderr.readline().decode()
        assert re.search(rf"sending to udpout:127\.0\.0\.1:{port}", line), line
        hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=30)
        assert hb is not None and hb.autopilot == 3
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        gcs.close()
