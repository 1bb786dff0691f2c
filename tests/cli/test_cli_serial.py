"""Serial links end to end: ``loiterpath upload/download --connect /dev/pts/N --baud 57600``.

A pseudo-terminal pair stands in for a telemetry radio's serial port; a small bridge (the radio
modem) carries its bytes to the embedded simulator's TCP port and back, as a byte stream like
the air link. The CLI opens the pty's slave side through pymavlink's serial driver (pyserial).
"""

from __future__ import annotations

import os
import select
import socket
import sys
import termios
import threading
import tty
from typing import Optional

import pytest

from loiterpath.cli import main
from loiterpath.files import read_mission
from loiterpath.link.mission import compare_missions
from loiterpath.sim import start_simulator
from loiterpath.testing.faults import stored_mission

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="pseudo-terminals as on Linux")

HOME = "-35.363262,149.165237,584"
PLAN = ["plan", "--from", "-35.3550,149.1500,100", "--heading", "90", "--airspeed", "22", "--bank-limit", "65",
        "--sensor", "-35.363262,149.175237", "--radius", "120", "--alt", "120", "--home", HOME]


class PtyRadio:
    """Bytes between a pty (the serial port a GCS opens: :attr:`path`) and a TCP peer."""

    def __init__(self, port: int):
        self.cut_after: Optional[int] = None  # bytes up after which the radio is pulled out
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no echo or line editing before the client sets the port up
        self.path = os.ttyname(self.slave)
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        self.sock.setblocking(False)
        os.set_blocking(self.master, False)
        self.to_pty = bytearray()
        self.bytes_up = self.bytes_down = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="pty-radio", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            want_write = [self.master] if self.to_pty else []
            r, w, _ = select.select([self.master, self.sock], want_write, [], 0.05)
            if self.master in r:
                try:
                    data = os.read(self.master, 4096)
                except (BlockingIOError, OSError):  # EIO while no one has the slave open
                    data = b""
                if data:
                    self.sock.sendall(data)
                    self.bytes_up += len(data)
                if self.cut_after is not None and self.bytes_up >= self.cut_after:
                    os.close(self.master)  # from the bridge's own thread: at once, mid-stream
                    self.master = None
                    return
            if self.sock in r:
                data = self.sock.recv(65536)
                if not data:
                    return
                self.to_pty += data
            if self.master in w:
                try:
                    n = os.write(self.master, self.to_pty)
                except BlockingIOError:
                    n = 0
                del self.to_pty[:n]
                self.bytes_down += n

    def baud(self) -> int:
        """The output speed the client set on the port (a termios B* constant)."""
        return termios.tcgetattr(self.slave)[5]

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        if self.master is not None:
            os.close(self.master)
        self.sock.close()
        os.close(self.slave)


@pytest.fixture
def radio():
    sim = start_simulator(listen="tcp:127.0.0.1:0", home=(-35.363262, 149.165237, 584.0), speedup=5.0)
    r = PtyRadio(sim.port)
    try:
        yield sim, r
    finally:
        r.close()
        sim.stop()


def test_upload_verify_download_over_a_serial_port(radio, tmp_path, capsys):
    sim, r = radio
    src = tmp_path / "mission.waypoints"
    assert main(PLAN + ["-o", str(src)]) == 0
    sent = read_mission(src)
    capsys.readouterr()

    assert main(["upload", str(src), "--connect", r.path, "--baud", "57600", "--timeout", "20", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert f"uploaded {len(sent.items)} item(s)" in out and "verified by download" in out
    assert r.baud() == termios.B57600  # --baud reached the serial port
    assert compare_missions(sent, stored_mission(sim)) == []  # the simulator holds what was sent

    got = tmp_path / "onboard.plan"  # JSON keeps every digit: an exact comparison
    assert main(["download", "--connect", r.path, "--baud", "57600", "--timeout", "20", "--quiet",
                 "-o", str(got)]) == 0
    assert f"downloaded {len(sent.items)} item(s)" in capsys.readouterr().out
    assert compare_missions(sent, read_mission(got)) == []
    assert r.bytes_up > 0 and r.bytes_down > 0


def test_device_comma_baud_form(radio, tmp_path, capsys):
    # MAVProxy's --master=/dev/ttyUSB0,57600 form: the baud after the comma wins over --baud
    _, r = radio
    got = tmp_path / "onboard.waypoints"
    assert main(["download", "--connect", f"{r.path},38400", "--timeout", "20", "--quiet", "-o", str(got)]) == 0
    assert r.baud() == termios.B38400
    assert read_mission(got).items  # at least the home item


def test_radio_unplugged_mid_upload_is_reported_failed(radio, tmp_path, capsys):
    _, r = radio
    src = tmp_path / "mission.waypoints"
    assert main(PLAN + ["-o", str(src)]) == 0
    capsys.readouterr()

    r.cut_after = 150  # the GCS heartbeat, MISSION_COUNT and a couple of the 7 items (~50 bytes each)
    rc = main(["upload", str(src), "--connect", r.path, "--baud", "57600", "--timeout", "20", "--quiet"])
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert rc == 1, cap
    assert "Traceback" not in cap.err and len(err.splitlines()) == 1, cap.err
    # it says what became of the mission (stored item by item: it may be partial)
    assert r.path in err and ("partial" in err or "may not be the one sent" in err), err
    assert "uploaded" not in cap.out


@pytest.mark.parametrize("command", ["upload", "download"])
def test_missing_serial_device_is_bad_input(command, tmp_path, capsys):
    src = tmp_path / "m.waypoints"
    assert main(PLAN + ["-o", str(src)]) == 0
    argv = ([command, str(src)] if command == "upload" else [command, "-o", str(tmp_path / "o.waypoints")])
    capsys.readouterr()
    assert main(argv + ["--connect", "/dev/ttyNOPE", "--baud", "57600", "--timeout", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "/dev/ttyNOPE" in err and "no such serial device" in err, err
    assert not (tmp_path / "o.waypoints").exists()


def test_device_path_with_colons(radio, tmp_path, capsys):
    # /dev/serial/by-path/pci-0000:00:14.0-usb-0:1:1.0-port0 names are common; pymavlink's own
    # string rules would open one as a UDP address
    _, r = radio
    link = tmp_path / "pci-0000:00:14.0-usb-0:1:1.0-port0"
    link.symlink_to(r.path)
    got = tmp_path / "onboard.waypoints"
    assert main(["download", "--connect", str(link), "--baud", "57600", "--timeout", "20", "--quiet",
                 "-o", str(got)]) == 0, capsys.readouterr().err
    assert r.baud() == termios.B57600
