"""SITL fixtures: a fake ``arduplane`` for launcher tests, and the real one when available.

``arduplane_sitl`` (reusable by end-to-end tests): a started :class:`ArduPlaneSITL` on a free
instance, or a skip that says why (no binary: set ARDUPLANE=/path/to/arduplane).
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path

import pytest

FAKE_SOURCE = Path(__file__).with_name("fake_arduplane.py")


def free_instance() -> int:
    """A SITL instance (0..255: ArduPlane keeps -I in 8 bits) whose ports are free right now."""
    from loiterpath.sim.arduplane import free_instance as pick

    return pick()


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


def start_sitl(binary, instance: int, speedup: float):
    """A started :class:`~loiterpath.sim.arduplane.ArduPlaneSITL` (plane model, CMAC home) on
    ``instance``, or on another free one if an xdist worker took it meanwhile."""
    from loiterpath.errors import OperationError
    from loiterpath.sim.arduplane import ArduPlaneSITL

    for attempt in range(3):
        sitl = ArduPlaneSITL(binary=binary, instance=instance, speedup=speedup,
                             ardupilot_tree=os.environ.get("ARDUPILOT_TREE") or None)
        try:
            sitl.start(timeout_s=float(os.environ.get("ARDUPLANE_START_TIMEOUT", "120")))
            return sitl
        except OperationError as exc:  # another xdist worker took the same instance meanwhile
            if "already in use" not in str(exc) or attempt == 2:
                raise
            instance = free_instance()
    raise AssertionError("unreachable")


@pytest.fixture
def arduplane_sitl(arduplane_binary, sitl_instance):
    """A running ArduPlane SITL (plane model, CMAC home, speedup from ARDUPLANE_SPEEDUP or 10);
    yields the :class:`~loiterpath.sim.arduplane.ArduPlaneSITL`; stopped afterwards."""
    sitl = start_sitl(arduplane_binary, sitl_instance, float(os.environ.get("ARDUPLANE_SPEEDUP", "10")))
    try:
        yield sitl
    finally:
        sitl.stop()
