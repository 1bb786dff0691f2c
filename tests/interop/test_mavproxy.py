"""MAVProxy (from PyPI, driven over a pseudo-terminal by pexpect, as a person types into it) against
the simulator and ArduPlane SITL: connect, ``wp load`` our ``.waypoints``, ``wp list`` equal,
``param show`` / ``param set``, ``mode AUTO``.

Every step waits for MAVProxy's own answer line (no sleeps), with a generous timeout; a timeout
fails with the end of MAVProxy's output.
"""

from __future__ import annotations

import fcntl
import io
import os
import re
import struct
import subprocess
import sys
import termios
import time

import pytest
from _interop_support import HOME, kill_group, plane_parm_value, read_waypoints, same_stored_item

pexpect = pytest.importorskip("pexpect", reason="pexpect is a test dependency (pip install -e '.[test]')")
from pexpect import fdpexpect  # noqa: E402
pytest.importorskip("MAVProxy", reason="MAVProxy is a test dependency (pip install -e '.[test]')")

#: One line of ``wp list``: command frame lat lon alt p1..p4 cur auto.
WP_LINE = re.compile(r"(\d+) (\d+) (-?\d+\.\d+) (-?\d+\.\d+) (-?\d+\.\d+) p1=(\S+) p2=(\S+) p3=(\S+) p4=(\S+) "
                     r"cur=(\d+) auto=(\d+)\r?\n")
NUMBER = r"(-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)"


def open_pty(rows: int = 200, cols: int = 400) -> tuple[int, int]:
    """(master, slave) of a new pseudo-terminal, without echo (commands typed are not printed back)."""
    master, slave = os.openpty()
    attrs = termios.tcgetattr(slave)
    attrs[3] &= ~termios.ECHO
    termios.tcsetattr(slave, termios.TCSANOW, attrs)
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
    return master, slave


class MavProxy:
    """One MAVProxy process on a pty, read and typed into with pexpect. ``connect_text``: what it
    printed until it had the parameters.

    Started by subprocess (exec straight after fork), not pexpect.spawn: pexpect's Python-level
    fork in a test process that runs gRPC's threads (MAVSDK's tests) can abort the child."""

    def __init__(self, master: str, workdir):
        env = dict(os.environ, HOME=str(workdir), TERM="dumb")  # HOME: no user's ~/.mavinit.scr
        fd, slave = open_pty()
        try:
            self.proc = subprocess.Popen([sys.executable, "-m", "MAVProxy.mavproxy", f"--master={master}", "--no-state"],
                                         stdin=slave, stdout=slave, stderr=slave, cwd=str(workdir), env=env,
                                         start_new_session=True)
        except BaseException:
            os.close(fd)
            raise
        finally:
            os.close(slave)
        self.log = io.StringIO()
        self.child = fdpexpect.fdspawn(fd, encoding="utf-8", codec_errors="replace", timeout=30)
        self.child.logfile_read = self.log
        try:
            self.expect(r"Detected vehicle", 30.0)
            self.expect(r"Received (\d+) parameters", 60.0)
        except BaseException:
            self.close()
            raise
        self.connect_text = self.log.getvalue()

    def expect(self, pattern, timeout_s: float = 20.0, what: str = ""):
        try:
            self.child.expect(pattern, timeout=timeout_s)
        except (pexpect.TIMEOUT, pexpect.EOF) as exc:
            kind = "exited" if isinstance(exc, pexpect.EOF) else f"printed no {what or pattern!r} within {timeout_s:g} s"
            pytest.fail(f"MAVProxy {kind}; its last output:\n{self.tail()}")
        return self.child.match

    def command(self, line: str) -> None:
        self.child.sendline(line)

    def tail(self, chars: int = 2500) -> str:
        return self.log.getvalue()[-chars:]

    def close(self) -> None:
        kill_group(self.proc.pid)   # MAVProxy leads its own session
        self.proc.wait(timeout=10)
        self.child.close()


@pytest.fixture(scope="module")
def mavproxy(target, tmp_path_factory):
    proxy = MavProxy(target.tcp, tmp_path_factory.mktemp("mavproxy"))
    try:
        yield proxy
    finally:
        proxy.close()
        assert proxy.proc.poll() is not None, "MAVProxy still running after teardown"


def load_mission(proxy: MavProxy, path) -> int:
    proxy.command(f"wp load {path}")
    sent = int(proxy.expect(r"Sent all (\d+) waypoints", what="'Sent all N waypoints'").group(1))
    proxy.expect(r"MISSION_ACK: TYPE_MISSION: ACCEPTED", what="the vehicle's MISSION_ACK ACCEPTED")
    return sent


def test_connect_reports_no_fence_breach(mavproxy, target):
    # ArduPlane without a fence reports no fence bits in SYS_STATUS; MAVProxy then says nothing
    assert "fence breach" not in mavproxy.connect_text.lower(), mavproxy.connect_text[-1500:]


def test_parameters_come_by_ftp(mavproxy, target):
    # MAVProxy asks for the parameter file over MAVLink FTP first; ArduPlane serves it (and the
    # simulator's AUTOPILOT_VERSION claims FTP): a vehicle that does not makes it wait out a timeout
    got = re.search(r"Received (\d+) parameters(.*)", mavproxy.connect_text)
    assert got and "(ftp)" in got.group(2), got.group(0) if got else mavproxy.connect_text[-500:]


def test_wp_load_and_list_equal(mavproxy, target, mission_files):
    ours = read_waypoints(mission_files[".waypoints"])
    assert load_mission(mavproxy, mission_files[".waypoints"]) == len(ours)

    mavproxy.command("wp list")
    count = int(mavproxy.expect(r"Requesting (\d+) waypoints", what="'Requesting N waypoints'").group(1))
    assert count == len(ours)
    listed = []
    for _ in range(count):
        g = mavproxy.expect(WP_LINE, what="a waypoint line").groups()
        listed.append({"command": int(g[0]), "frame": int(g[1]), "lat": float(g[2]), "lon": float(g[3]),
                       "alt": float(g[4]), "params": [float(v) for v in g[5:9]], "autocontinue": int(g[10])})
    # seq 0 is the vehicle's home, not the uploaded one
    assert abs(listed[0]["lat"] - HOME[0]) < 1e-5 and abs(listed[0]["lon"] - HOME[1]) < 1e-5
    for k, (mine, got) in enumerate(zip(ours[1:], listed[1:]), start=1):
        # `wp list` prints params with one decimal; ours are whole numbers
        assert same_stored_item(mine, got) == [], f"item {k}: {got}"


def show(proxy: MavProxy, name: str) -> float:
    proxy.command(f"param show {name}")
    return float(proxy.expect(rf"{name}\s+{NUMBER}\r?\n", what=f"{name}'s value").group(1))


def test_param_show(mavproxy, target):
    assert show(mavproxy, "WP_LOITER_RAD") == plane_parm_value("WP_LOITER_RAD")
    assert show(mavproxy, "NAVL1_PERIOD") == pytest.approx(plane_parm_value("NAVL1_PERIOD"))


def set_param(proxy: MavProxy, name: str, value: float, old: float, timeout_s: float = 15.0) -> float:
    """``param set`` (MAVProxy sends it in the background), then ``param show`` until the vehicle's
    PARAM_VALUE has replaced ``old``; returns the value shown then (``old`` if it never changed)."""
    proxy.command(f"param set {name} {value:g}")
    deadline = time.monotonic() + timeout_s
    shown = show(proxy, name)
    while shown == old and time.monotonic() < deadline:
        time.sleep(0.2)
        shown = show(proxy, name)
    return shown


def test_param_set_stores_by_type(mavproxy, target):
    # WP_LOITER_RAD is an INT16 on ArduPlane: 78.6 is stored (and sent back) as 78
    loiter, period = plane_parm_value("WP_LOITER_RAD"), plane_parm_value("NAVL1_PERIOD")
    try:
        assert set_param(mavproxy, "WP_LOITER_RAD", 78.6, loiter) == 78.0
        assert set_param(mavproxy, "NAVL1_PERIOD", 17.5, period) == 17.5
    finally:
        for name, default in (("WP_LOITER_RAD", loiter), ("NAVL1_PERIOD", period)):
            now = show(mavproxy, name)
            if now != default:
                set_param(mavproxy, name, default, now)


def test_mode_auto(mavproxy, target, mission_files):
    load_mission(mavproxy, mission_files[".waypoints"])
    mavproxy.command("mode AUTO")
    mavproxy.expect(r"DO_SET_MODE: ACCEPTED", what="COMMAND_ACK DO_SET_MODE ACCEPTED")
    mavproxy.expect(r"Mode AUTO", what="the HEARTBEAT's mode AUTO")
