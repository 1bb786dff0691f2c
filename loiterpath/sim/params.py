"""The simulator's parameters as ArduPlane serves them: typed, stored as typed, answered as it answers.

Measured on ArduPlane SITL 4.7 (tests/interop/arduplane_observations.json): each parameter has one
MAVLink type (INT8, INT16, INT32 or REAL32) whatever type a PARAM_SET says; an integer parameter
stores the value truncated toward zero and clamped to its type's range (78.6 -> 78, -79.7 -> -79,
40000 -> 32767 in an INT16); a REAL32 one stores the nearest float32. A read by name is answered
with ``param_index`` 65535; an unknown name or index, and a PARAM_SET of an unknown name, get no
answer at all.

The simulator serves a small set (the ones its flight model reads, plus a few that ground stations
read on connect), not ArduPlane's 1401.
"""

from __future__ import annotations

import math
import struct
from typing import Iterator, MutableMapping, Optional

from pymavlink.dialects.v20 import ardupilotmega as mav2

INT8, INT16, INT32, REAL32 = (mav2.MAV_PARAM_TYPE_INT8, mav2.MAV_PARAM_TYPE_INT16, mav2.MAV_PARAM_TYPE_INT32,
                              mav2.MAV_PARAM_TYPE_REAL32)

#: ArduPlane's type for each parameter the simulator may serve (measured on ArduPlane 4.7).
PARAM_TYPES: dict[str, int] = {
    "AIRSPEED_CRUISE": REAL32, "AIRSPEED_MIN": INT16, "AIRSPEED_MAX": INT16, "ROLL_LIMIT_DEG": REAL32,
    "PTCH_LIM_MAX_DEG": REAL32, "PTCH_LIM_MIN_DEG": REAL32, "NAVL1_PERIOD": REAL32, "NAVL1_DAMPING": REAL32,
    "NAVL1_XTRACK_I": REAL32, "NAVL1_LIM_BANK": REAL32, "WP_RADIUS": INT16, "WP_MAX_RADIUS": INT16,
    "WP_LOITER_RAD": INT16, "RTL_RADIUS": INT16, "RTL_ALTITUDE": REAL32, "TKOFF_ALT": INT16, "TKOFF_DIST": INT16,
    "TECS_CLMB_MAX": REAL32, "TECS_SINK_MAX": REAL32, "TECS_TIME_CONST": REAL32, "TRIM_THROTTLE": INT8,
    "THR_MAX": INT8, "ARSPD_USE": INT8, "ARMING_CHECK": INT32, "FENCE_ENABLE": INT8, "BATT_MONITOR": INT8,
    "BATT_CAPACITY": INT32, "FORMAT_VERSION": INT16, "SIM_LOIT_EXIT": INT8,
}
#: Parameters served besides the flight model's, with ArduPlane SITL's values (ground stations read them).
EXTRA_DEFAULTS: dict[str, float] = {
    "ARSPD_USE": 1.0, "ARMING_CHECK": 1.0, "FENCE_ENABLE": 0.0, "BATT_MONITOR": 4.0, "BATT_CAPACITY": 3300.0,
    "FORMAT_VERSION": 13.0,
}
_RANGES = {INT8: (-128, 127), INT16: (-32768, 32767), INT32: (-2**31, 2**31 - 1)}
#: ``param_index`` of the answer to a read by name (ArduPilot sends -1 as uint16).
INDEX_BY_NAME = 65535


def param_type(name: str) -> int:
    """The MAVLink type ArduPlane gives ``name`` (REAL32 for names it is not known to have)."""
    return PARAM_TYPES.get(name, REAL32)


def stored_value(ptype: int, value: float) -> Optional[float]:
    """``value`` as a parameter of type ``ptype`` stores it, or None when it is not finite (ignored)."""
    if not math.isfinite(value):
        return None
    if ptype in _RANGES:
        lo, hi = _RANGES[ptype]
        return float(max(lo, min(hi, math.trunc(value))))
    return struct.unpack("<f", struct.pack("<f", max(-3.4e38, min(3.4e38, value))))[0]


class ParamTable:
    """The parameters a server answers with, over the vehicle's live dict ``live``.

    The vehicle's own names keep living in ``live`` (the flight model reads them there); the
    :data:`EXTRA_DEFAULTS` live here. Names are served in sorted order (indices 0..count-1).
    """

    def __init__(self, live: MutableMapping[str, float]):
        self.live = live
        self.extra: dict[str, float] = {k: v for k, v in EXTRA_DEFAULTS.items() if k not in live}
        for name in list(live):
            v = stored_value(param_type(name), float(live[name]))
            if v is not None:
                live[name] = v
        self._names: Optional[list[str]] = None

    def names(self) -> list[str]:
        keys = set(self.live) | set(self.extra)
        if self._names is None or len(self._names) != len(keys):
            # ArduPlane's index 0 is FORMAT_VERSION; the rest here in name order
            self._names = sorted(keys, key=lambda k: (k != "FORMAT_VERSION", k))
        return self._names

    def __len__(self) -> int:
        return len(self.names())

    def __contains__(self, name: str) -> bool:
        return name in self.live or name in self.extra

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def get(self, name: str) -> float:
        return float(self.live[name]) if name in self.live else float(self.extra[name])

    def index(self, name: str) -> int:
        return self.names().index(name)

    def set(self, name: str, value: float) -> Optional[float]:
        """Store ``value`` as the parameter's type does; the stored value, or None if ignored."""
        if name not in self:
            return None
        v = stored_value(param_type(name), float(value))
        if v is None:
            return None
        if name in self.live:
            self.live[name] = v
        else:
            self.extra[name] = v
        return v
