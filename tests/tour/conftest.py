"""Tour tests use the independent brute-force reference of the Dubins tests."""

import sys
from pathlib import Path

_DUBINS = str(Path(__file__).resolve().parents[1] / "dubins")
if _DUBINS not in sys.path:
    sys.path.insert(0, _DUBINS)
