"""Helpers for the interop tests (ports, vehicles, mavsdk_server, our files' items).

See conftest.py for the fixtures built from these.
"""
from __future__ import annotations

import fcntl
import os
import random
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Optional

import pytest

#: ArduPilot's SITL home (CMAC), used by both targets so the checks are the same.
HOME = (-35.363262, 149.165237, 584.0)
#: Slow enough that the autopilots' mission-protocol timeouts (8 s of SIM time, in ArduPlane and the
#: simulator alike: 0.8 s of wall time at speedup 10) outlast a loaded 2-core machine's delays.
SPEEDUP = 4.0
#: The project's ArduPlane defaults, loaded by the simulator and by ArduPlane SITL alike.
PLANE_PARM = Path(__file__).resolve().parents[2] / "loiterpath" / "sim" / "plane.parm"


def plane_parm_value(name: str) -> float:
    """A parameter's value in the project's ``plane.parm`` (what both targets boot with)."""
    for line in PLANE_PARM.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0] == name:
            return float(parts[1])
    raise KeyError(name)


# ----------------------------------------------------------------------------- ports
def _bindable(port: int) -> bool:
    for kind in (socket.SOCK_DGRAM, socket.SOCK_STREAM):
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind(("0.0.0.0", port))
            except OSError:
                return False
    return True


def free_port() -> int:
    """A port free for UDP and TCP now, drawn below Linux's ephemeral range (32768..) so that no
    port-0 bind of a parallel test can take it between this probe and its use."""
    rng = random.Random()
    for _ in range(500):
        port = rng.randrange(20000, 32000)
        if _bindable(port):
            return port
    raise RuntimeError("no free port in 20000..32000")


@contextmanager
def exclusive_port(port: int, timeout_s: float = 60.0) -> Iterator[None]:
    """Hold a machine-wide lock for a well-known port (e.g. MAVSDK's 14540) so that parallel test
    workers that need the same port take turns, then wait until nothing else binds it."""
    path = Path(tempfile.gettempdir()) / f"loiterpath-port-{port}.lock"
    with open(path, "a+") as fh:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    pytest.fail(f"port {port}: lock {path} held for over {timeout_s:g} s")
                time.sleep(0.1)
        try:
            while not _bindable(port):
                if time.monotonic() > deadline:
                    pytest.fail(f"port {port} is taken by a process outside these tests")
                time.sleep(0.2)
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


# ----------------------------------------------------------------------------- vehicles
@dataclass
class Target:
    """A running vehicle: ``kind`` "sim" or "arduplane"; ``tcp``: pymavlink/MAVProxy address of a
    TCP MAVLink port; ``mavsdk_url``: how MAVSDK reaches it (``udpin://...`` where the vehicle sends
    first, ``udpout://...`` where it only answers)."""

    kind: str
    tcp: str
    mavsdk_url: str
    home: tuple[float, float, float] = HOME
    stop: Callable[[], None] = field(default=lambda: None, repr=False)


def start_sim(udp_port: Optional[int]) -> Target:
    """The embedded simulator at :data:`HOME` on TCP, sending by UDP to ``udp_port`` (if given) as
    ``loiterpath sim --out udpout:127.0.0.1:PORT`` does, or listening on UDP otherwise."""
    from loiterpath.sim import start_simulator

    if udp_port is not None:
        sim = start_simulator(listen=["tcp:127.0.0.1:0"], out=[f"udpout:127.0.0.1:{udp_port}"], home=HOME,
                              speedup=SPEEDUP)
        url = f"udpin://127.0.0.1:{udp_port}"
    else:
        sim = start_simulator(listen=["tcp:127.0.0.1:0", "udpin:127.0.0.1:0"], home=HOME, speedup=SPEEDUP)
        url = f"udpout://127.0.0.1:{sim.server.endpoints[1][2]}"
    return Target("sim", sim.connection_strings[0], url, stop=sim.stop)


def arduplane_binary() -> Path:
    """The ArduPlane SITL binary from $ARDUPLANE (or PATH), or a skip saying why."""
    from loiterpath.sim.arduplane import find_arduplane

    env = os.environ.get("ARDUPLANE", "").strip()
    path = find_arduplane()
    if path is None:
        pytest.skip(f"ARDUPLANE={env} does not exist" if env else
                    "no ArduPlane SITL binary: set ARDUPLANE=/path/to/arduplane (see sitl/README.md)")
    if not os.access(path, os.X_OK):
        pytest.skip(f"ArduPlane SITL binary {path} is not executable")
    return path


def start_arduplane(udp_port: Optional[int]) -> Target:
    from loiterpath.errors import OperationError
    from loiterpath.sim.arduplane import ArduPlaneSITL, free_instance

    binary = arduplane_binary()
    # SERIAL1 as a UDP client: ArduPlane then sends to the port first, as sim_vehicle.py's MAVProxy --out does
    extra = [f"--serial1=udpclient:127.0.0.1:{udp_port}"] if udp_port is not None else []
    lat, lon, alt = HOME
    for attempt in range(3):
        sitl = ArduPlaneSITL(binary=binary, home=(lat, lon, alt, 353.0), instance=free_instance(),
                             speedup=SPEEDUP, extra_args=extra)
        try:
            sitl.start(timeout_s=float(os.environ.get("ARDUPLANE_START_TIMEOUT", "120")))
            break
        except OperationError as exc:  # another worker took the instance between probe and start
            if "already in use" not in str(exc) or attempt == 2:
                raise
    try:
        wait_home_set(sitl.connection_string, timeout_s=60.0)
    except BaseException:
        sitl.stop()
        raise
    url = f"udpin://127.0.0.1:{udp_port}" if udp_port is not None else f"tcpout://127.0.0.1:{sitl.port + 2}"
    return Target("arduplane", sitl.connection_string, url, stop=sitl.stop)


def wait_home_set(connection: str, timeout_s: float) -> None:
    """Wait until the vehicle has set its home (HOME_POSITION away from 0,0): before that ArduPlane
    returns a zero home as mission item 0, and refuses mission uploads for a moment after boot."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(connection, source_system=254, source_component=190)
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = conn.recv_match(type="HOME_POSITION", blocking=True, timeout=1.0)
            if m is not None and (m.latitude != 0 or m.longitude != 0):
                return
        pytest.fail(f"{connection}: no HOME_POSITION with a home set within {timeout_s:g} s")
    finally:
        conn.close()


# ----------------------------------------------------------------------------- mavsdk_server
#: Run as ``python -c PDEATHSIG_EXEC binary args...``: asks Linux to SIGKILL this process when its
#: parent (the test process) dies, then becomes ``binary``; so even a killed test run leaves no
#: mavsdk_server behind. Not a preexec_fn: forking a process that runs gRPC's threads into Python
#: code (rather than straight into exec, as subprocess does without one) can abort the child.
PDEATHSIG_EXEC = ("import ctypes, os, signal, sys\n"
                  "try:\n    ctypes.CDLL(None).prctl(1, int(signal.SIGKILL), 0, 0, 0)\n"
                  "except (OSError, AttributeError):\n    pass\n"
                  "os.execv(sys.argv[1], sys.argv[1:])\n")


def mavsdk_server_binary() -> Path:
    import mavsdk_grpc.bin

    return Path(mavsdk_grpc.bin.__file__).with_name("mavsdk_server")


class MavsdkServer:
    """MAVSDK's bundled ``mavsdk_server`` on ``url`` (its gRPC port chosen by itself: ``-p 0``).

    mavsdk_server opens its gRPC port only once it has discovered a system, so :meth:`start`
    returning means MAVSDK found the vehicle. :meth:`stop` kills it (idempotent)."""

    def __init__(self, url: Optional[str]):
        self.url = url
        self.lines: list[str] = []
        self.grpc_port: Optional[int] = None
        self._found = threading.Event()
        self.proc: Optional[subprocess.Popen] = None

    def start(self, timeout_s: float = 30.0) -> "MavsdkServer":
        cmd = [sys.executable, "-c", PDEATHSIG_EXEC, str(mavsdk_server_binary()), "-p", "0"]
        cmd += [self.url] if self.url else []
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, errors="replace")
        threading.Thread(target=self._read, daemon=True).start()
        if not self._found.wait(timeout_s):
            self.stop()
            where = self.url or "its default udpin://0.0.0.0:14540"
            pytest.fail(f"mavsdk_server found no vehicle on {where} within {timeout_s:g} s; it said:\n"
                        + self.tail())
        return self

    def _read(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for line in self.proc.stdout:
            line = re.sub(r"\x1b\[[0-9;]*m", "", line.rstrip("\n"))
            self.lines.append(line)
            m = re.search(r"listen on \S*?:(\d+)", line)
            if m and self.grpc_port is None:
                self.grpc_port = int(m.group(1))
                self._found.set()

    def tail(self, n: int = 20) -> str:
        return "\n".join(self.lines[-n:])

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
        if self.proc is not None:
            self.proc.wait(timeout=10)


# ----------------------------------------------------------------------------- MAVProxy
def kill_group(pid: int) -> None:
    """SIGKILL a process group (a child started with ``start_new_session`` leads its own)."""
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


# ----------------------------------------------------------------------------- our files
#: A route from a flying pose near home to a sensor 1.5 km away, as the README plans it.
PLAN_ARGS = ["--from", "-35.3632,149.1652,120", "--heading", "250", "--airspeed", "22", "--bank-limit", "45",
             "--sensor", "-35.352,149.178", "--radius", "150", "--alt", "100", "--turns", "3",
             "--home", f"{HOME[0]},{HOME[1]},{HOME[2]:g}"]


#: ArduPilot answers a download with the frame it stores: *_INT frames come back as their float twins.
DOWNLOAD_FRAME = {5: 0, 6: 3, 11: 10}


def same_stored_item(sent: dict, got: dict) -> list[str]:
    """Differences between an item as our file has it and as the vehicle returned it, allowing only
    for ArduPilot's storage: 1e-7 deg positions, altitude in whole centimetres (truncated), the
    float frame for an *_INT one. Items are dicts with command, frame, params (4), lat, lon, alt."""
    out = []
    for key in ("command", "autocontinue"):
        if sent[key] != got[key]:
            out.append(f"{key} {sent[key]} != {got[key]}")
    if DOWNLOAD_FRAME.get(sent["frame"], sent["frame"]) != DOWNLOAD_FRAME.get(got["frame"], got["frame"]):
        out.append(f"frame {sent['frame']} != {got['frame']}")
    for i, (a, b) in enumerate(zip(sent["params"], got["params"]), start=1):
        if abs(a - b) > 1e-4 * max(1.0, abs(a)):
            out.append(f"param{i} {a} != {b}")
    for key in ("lat", "lon"):
        if abs(sent[key] - got[key]) > 1.5e-7:
            out.append(f"{key} {sent[key]:.7f} != {got[key]:.7f}")
    if abs(sent["alt"] - got["alt"]) > 0.011:
        out.append(f"alt {sent['alt']:.3f} != {got['alt']:.3f}")
    return out


def read_waypoints(path: Path) -> list[dict]:
    """A QGC WPL 110 file's items, parsed here (not through our writer's code)."""
    lines = path.read_text().splitlines()
    assert lines[0].strip() == "QGC WPL 110", f"{path}: not a QGC WPL 110 file"
    items = []
    for line in lines[1:]:
        if not line.strip():
            continue
        f = line.split("\t")
        items.append({"seq": int(f[0]), "current": int(f[1]), "frame": int(f[2]), "command": int(f[3]),
                      "params": [float(v) for v in f[4:8]], "lat": float(f[8]), "lon": float(f[9]),
                      "alt": float(f[10]), "autocontinue": int(f[11])})
    return items
