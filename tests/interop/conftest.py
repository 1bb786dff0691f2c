"""Fixtures for the interop tests: real ground-station clients (MAVSDK's bundled mavsdk_server,
MAVProxy) against the embedded simulator and, where $ARDUPLANE is set, real ArduPlane SITL.

``target`` (module scope, parametrised ``sim`` / ``arduplane``, the latter marked ``sitl``): a
running vehicle at CMAC that sends MAVLink by UDP to ``target.udp_port`` (as SITL, MAVProxy
``--out`` and routers do, so a client that only listens finds it) and serves MAVProxy on
``target.tcp``. ``mission_files``: our ``.plan`` and ``.waypoints``, written by ``loiterpath plan``.
Every process a fixture starts (ArduPlane, mavsdk_server, MAVProxy) is killed in its teardown.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Iterator

import pytest

# Before MAVSDK imports gRPC: with gRPC's fork handlers on, a process forked while its threads run
# (multiprocessing "fork" in other tests on the same xdist worker, pexpect) fails about 1 time in 10
# (measured: 4 of 40 multiprocessing forks, 12 of 40 pexpect spawns; 0 of 40 each with this off).
os.environ.setdefault("GRPC_ENABLE_FORK_SUPPORT", "false")
from _interop_support import PLAN_ARGS, Target, free_port, start_arduplane, start_sim

TARGETS = ["sim", pytest.param("arduplane", marks=pytest.mark.sitl)]


@pytest.fixture(scope="module", params=TARGETS)
def target(request) -> Iterator[Target]:
    port = free_port()
    t = start_sim(port) if request.param == "sim" else start_arduplane(port)
    try:
        yield t
    finally:
        t.stop()


@pytest.fixture(scope="module")
def mission_files(tmp_path_factory) -> dict[str, Path]:
    """``{".plan": path, ".waypoints": path}`` written by ``loiterpath plan ... -o x.plan -o x.waypoints``."""
    folder = tmp_path_factory.mktemp("mission")
    out = {ext: folder / f"mission{ext}" for ext in (".plan", ".waypoints")}
    cmd = [sys.executable, "-m", "loiterpath", "plan", *PLAN_ARGS]
    for path in out.values():
        cmd += ["-o", str(path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"loiterpath plan failed ({done.returncode}): {done.stderr}"
    for path in out.values():
        assert path.is_file(), f"loiterpath plan did not write {path}"
    return out


