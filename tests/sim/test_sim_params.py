"""The simulator's parameter storage against an independent model of ArduPlane's (numpy casts)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, strategies as st

from loiterpath.sim.params import INT8, INT16, INT32, REAL32, ParamTable, param_type, stored_value

_NP = {INT8: np.int8, INT16: np.int16, INT32: np.int32}


def _reference(ptype: int, value: float) -> float:
    """ArduPilot (measured): integers truncate toward zero and saturate; REAL32 rounds to float32."""
    if ptype == REAL32:
        return float(np.float32(value))
    info = np.iinfo(_NP[ptype])
    return float(min(max(np.trunc(value), info.min), info.max))


@given(st.sampled_from([INT8, INT16, INT32, REAL32]), st.floats(-1e12, 1e12, allow_nan=False))
def test_stored_value_matches_the_reference(ptype, value):
    assert stored_value(ptype, value) == _reference(ptype, value)


def test_measured_examples_and_non_finite():
    assert stored_value(INT16, 78.6) == 78.0 and stored_value(INT16, -79.7) == -79.0
    assert stored_value(INT16, 40000.0) == 32767.0 and stored_value(INT8, -300.0) == -128.0
    assert stored_value(REAL32, 22.37) == float(np.float32(22.37))
    assert stored_value(INT16, math.nan) is None and stored_value(REAL32, math.inf) is None


def test_table_over_the_live_dict():
    live = {"WP_LOITER_RAD": 80.4, "AIRSPEED_CRUISE": 22.0}
    t = ParamTable(live)
    assert live["WP_LOITER_RAD"] == 80.0                 # stored as typed from the start
    assert t.names()[0] == "FORMAT_VERSION" and "ARMING_CHECK" in t and "NOPE" not in t
    assert t.set("WP_LOITER_RAD", -120.9) == -120.0 and live["WP_LOITER_RAD"] == -120.0
    assert t.set("ARMING_CHECK", 0.0) == 0.0 and t.get("ARMING_CHECK") == 0.0 and "ARMING_CHECK" not in live
    assert t.set("NOPE", 1.0) is None and t.set("WP_LOITER_RAD", math.nan) is None
    assert param_type("WP_LOITER_RAD") == INT16 and param_type("AIRSPEED_CRUISE") == REAL32
    assert len(t) == len(set(t.names())) == len(live) + len(t.extra)
