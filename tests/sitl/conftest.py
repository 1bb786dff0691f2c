"""SITL fixtures: a fake ``arduplane`` for launcher tests, and the real one when available.

``arduplane_sitl`` (reusable by end-to-end tests): a started :class:`ArduPlaneSITL` on a free
instance, or a skip that says why (no binary: set ARDUPLANE=/path/to/arduplane).
"""

from __future__ import annotations

import os
import random
import socket
import stat
import sys
from pathlib import Path

import pytest

FAKE_SOURCE = Path(__file__).with_name("fake_arduplane.py")


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_instance(lo: int = 50, hi: int = 5000) -> int:
    """A SITL instance number whose ports 5760+10N .. +9 are free right now."""
    rng = random.Random()
    for _ in range(200):
        n = rng.randrange(lo, hi)
        if all(_port_free(5760 + 10 * n + k) for k in (0, 2, 3)):
            return n
    raise RuntimeError("no free SITL instance found")


@pytest.fixture
def sitl_instance() -> int:
    return free_instance()


@pytest.fixture
def fake_arduplane(tmp_path) -> Path:
    """An executable fake ``arduplane`` (a Python script run by this interpreter)."""
    folder = tmp_path / "fakebin"
    folder.mkdir()
    exe = folder / "arduplane"
    exe.write_text(f"#!{sys.executable}\n" + FAKE_SOURCE.read_text())
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return exe


@pytest.fixture
def arduplane_binary() -> Path:
    """The real ArduPlane SITL binary from ARDUPLANE (or PATH); skips with the reason otherwise."""
    from loiterpath.sim.arduplane import find_arduplane

    env = os.environ.get("ARDUPLANE", "").strip()
    path = find_arduplane()
    if path is None:
        if env:
            pytest.skip(f"ARDUPLANE={env} does not exist")
        pytest.skip("no ArduPlane SITL binary: set ARDUPLANE=/path/to/ardupilot/build/sitl/bin/arduplane "
                    "(see sitl/README.md)")
    if not os.access(path, os.X_OK):
        pytest.skip(f"ArduPlane SITL binary {path} is not executable")
    return path


@pytest.fixture
def arduplane_sitl(arduplane_binary, sitl_instance):
    """A running ArduPlane SITL (plane model, CMAC home, speedup from ARDUPLANE_SPEEDUP or 10);
    yields the :class:`~loiterpath.sim.arduplane.ArduPlaneSITL`; stopped afterwards."""
    from loiterpath.sim.arduplane import ArduPlaneSITL

    speedup = float(os.environ.get("ARDUPLANE_SPEEDUP", "10"))
    sitl = ArduPlaneSITL(binary=arduplane_binary, instance=sitl_instance, speedup=speedup,
                         ardupilot_tree=os.environ.get("ARDUPILOT_TREE") or None)
    sitl.start(timeout_s=float(os.environ.get("ARDUPLANE_START_TIMEOUT", "120")))
    try:
        yield sitl
    finally:
        sitl.stop()
