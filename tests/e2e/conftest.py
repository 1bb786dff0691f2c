"""End-to-end fixtures: the ArduPlane SITL fixtures of tests/sitl (loaded by path: test folders are
not packages) and the scenario helpers' folder on sys.path."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

_spec = importlib.util.spec_from_file_location("_loiterpath_sitl_conftest", HERE.parent / "sitl" / "conftest.py")
_sitl = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_sitl)

# re-exported fixtures (pytest collects fixtures that are attributes of a conftest module)
arduplane_binary = _sitl.arduplane_binary
sitl_instance = _sitl.sitl_instance
arduplane_sitl = _sitl.arduplane_sitl
