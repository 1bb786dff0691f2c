"""``loiterpath sim``: argument handling and a real run stopped with Ctrl-C (SIGINT)."""

from __future__ import annotations

import hashlib
import math
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from _server_support import connect, wait_for

from loiterpath.cli import build_parser, main
from loiterpath.cli.sim import signing_key
from loiterpath.mission.turn_radius import wind_from as wind_vector
from loiterpath.errors import InputError


def test_help_has_an_example(capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["sim", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "example:" in out and "loiterpath sim --listen udpin:127.0.0.1:14550" in out


def test_wind_and_key_conversions():
    east, north = wind_vector(270.0, 5.0)           # from the west: blows towards the east
    assert east == pytest.approx(5.0) and north == pytest.approx(0.0, abs=1e-12)
    east, north = wind_vector(0.0, 3.0)             # from the north: blows south
    assert north == pytest.approx(-3.0)
    assert signing_key("00" * 32) == bytes(32)
    assert signing_key("my passphrase") == hashlib.sha256(b"my passphrase").digest()
    with pytest.raises(InputError):
        wind_vector(0.0, -1.0)
    assert not math.isnan(wind_vector(10.0, 0.0)[0])


@pytest.mark.parametrize("argv", [["sim", "--home", "1,2"], ["sim", "--airborne", "1,2,3"],
                                  ["sim", "--listen", "udpin:10.0.0.1:14550"], ["sim", "--speedup", "0"],
                                  ["sim", "--param", "NOEQUALS"], ["sim", "--param", "X=nan"],
                                  ["sim", "--gust", "nan"], ["sim", "--gust", "-1"], ["sim", "--gps-noise", "-1"],
                                  ["sim", "--gps-noise", "inf"], ["sim", "--seed", "-1"],
                                  ["sim", "--wind-speed", "-2"], ["sim", "--wind-from", "inf"]])
def test_bad_input_exits_2(argv, capsys):
    assert main(argv) == 2
    assert "error" in capsys.readouterr().err


def test_runs_until_ctrl_c():
    # port 0: the system picks a free port, and the status line on stderr says which (a port
    # probed free beforehand could be taken by another test meanwhile)
    proc = subprocess.Popen([sys.executable, "-m", "loiterpath", "sim", "--listen", "udpin:127.0.0.1:0",
                             "--speedup", "10"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    seen = ""
    found = None
    while found is None:  # (until the status line, or the end of stderr if the process exits)
        line = proc.stderr.readline().decode()
        seen += line
        found = re.search(r"listening on udpout:127\.0\.0\.1:(\d+)", line)
        assert line or found, seen
    port = int(found.group(1))
    try:
        m = None
        deadline = time.monotonic() + 60
        while m is None and time.monotonic() < deadline:
            try:
                m = connect(f"udpout:127.0.0.1:{port}", timeout_s=2.0)
            except AssertionError:
                if proc.poll() is not None:
                    break
        assert m is not None, proc.stderr.read().decode() if proc.poll() is not None else "no heartbeat"
        hb = wait_for(m, "HEARTBEAT")
        assert hb.type == 1
        m.close()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
