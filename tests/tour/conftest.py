"""Tour tests: the independent brute-force reference of the Dubins tests on sys.path, and the
ArduPlane SITL fixtures of tests/sitl (loaded by path, as tests/e2e does)."""

import importlib.util
import os
import sys
from pathlib import Path

import pytest

_TESTS = Path(__file__).resolve().parents[1]
_DUBINS = str(_TESTS / "dubins")
if _DUBINS not in sys.path:
    sys.path.insert(0, _DUBINS)

_spec = importlib.util.spec_from_file_location("_loiterpath_sitl_conftest_tour", _TESTS / "sitl" / "conftest.py")
_sitl = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_sitl)

arduplane_binary = _sitl.arduplane_binary
sitl_instance = _sitl.sitl_instance
arduplane_sitl = _sitl.arduplane_sitl


@pytest.fixture
def arduplane_sitl_handover(arduplane_binary, sitl_instance):
    """ArduPlane SITL at a speed-up for a timed hand-over (ARDUPLANE_HANDOVER_SPEEDUP or 5: the
    link's wall-clock costs grow with the speed-up, and the brief times the hand-over at 1-5x)."""
    sitl = _sitl.start_sitl(arduplane_binary, sitl_instance, float(os.environ.get("ARDUPLANE_HANDOVER_SPEEDUP", "5")))
    try:
        yield sitl
    finally:
        sitl.stop()
