"""Tour tests: the independent brute-force reference of the Dubins tests on sys.path, and the
ArduPlane SITL fixtures of tests/sitl (loaded by path, as tests/e2e does)."""

import importlib.util
import sys
from pathlib import Path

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
