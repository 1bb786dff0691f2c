"""Mission items as the autopilot stores them, independent of files and links.

Positions are WGS84 degrees and metres; ``frame`` and ``command`` are MAVLink numbers. The item's
sequence number is its index in :attr:`Mission.items`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, Optional

# MAVLink numbers used across the project (the same as pymavlink's mavutil.mavlink constants).
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_LOITER_TURNS = 18
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_LOITER_TO_ALT = 31
MAV_CMD_CONDITION_DELAY = 112
MAV_CMD_CONDITION_DISTANCE = 114
MAV_CMD_DO_JUMP = 177
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_LAND_START = 189
MAV_CMD_DO_SET_MISSION_CURRENT = 224
MAV_CMD_MISSION_START = 300
MAV_CMD_NAV_RALLY_POINT = 5100
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_FIXED_WING = 1
# MAV_SEVERITY
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_NOTICE = 5
MAV_SEVERITY_INFO = 6
# MAV_MISSION_TYPE
MAV_MISSION_TYPE_MISSION = 0
MAV_MISSION_TYPE_FENCE = 1
MAV_MISSION_TYPE_RALLY = 2
# MAV_MISSION_RESULT
MAV_MISSION_ACCEPTED = 0
MAV_MISSION_ERROR = 1
MAV_MISSION_UNSUPPORTED_FRAME = 2
MAV_MISSION_UNSUPPORTED = 3
MAV_MISSION_NO_SPACE = 4
MAV_MISSION_INVALID = 5
MAV_MISSION_INVALID_PARAM1 = 6
MAV_MISSION_INVALID_PARAM5_X = 10
MAV_MISSION_INVALID_PARAM6_Y = 11
MAV_MISSION_INVALID_PARAM7 = 12
MAV_MISSION_INVALID_SEQUENCE = 13
MAV_MISSION_DENIED = 14
MAV_MISSION_OPERATION_CANCELLED = 15
#: The non-INT frame of each ``*_INT`` frame (ArduPilot downloads and QGC .plan files use these).
NON_INT_FRAME = {
    MAV_FRAME_GLOBAL_INT: MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: MAV_FRAME_GLOBAL_TERRAIN_ALT,
}
AUTOPILOTS = ("ardupilot", "px4")
#: Frames whose x/y are latitude/longitude (ranges -90..90 and -180..180 apply).
GLOBAL_FRAMES = frozenset({MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_INT,
                           MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_FRAME_GLOBAL_TERRAIN_ALT,
                           MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})
#: MAV_CMD_NAV_* commands are numbered below this (MAVLink's NAV_LAST is 95): they need an altitude.
NAV_COMMAND_END = 100
FLOAT32_MAX = 3.4028234663852886e38
INT32_MAX = 2**31 - 1
#: What a person calls each MissionItem field in an error message.
FIELD_NAMES = {
    "command": "command", "frame": "frame", "param1": "param1", "param2": "param2", "param3": "param3",
    "param4": "param4", "lat_deg": "latitude", "lon_deg": "longitude", "alt_m": "altitude",
    "autocontinue": "autocontinue", "current": "current",
}


@dataclass(frozen=True)
class MissionItem:
    """One mission item: a MAVLink command, its frame, params 1-4 and a position.

    ``lat_deg``/``lon_deg`` are degrees (WGS84), ``alt_m`` metres in ``frame`` (6 = above home).
    """

    command: int
    frame: int = MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0
    autocontinue: bool = True
    current: bool = False

    @property
    def params(self) -> tuple[float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4)

    @property
    def lat_e7(self) -> int:
        """Latitude as MISSION_ITEM_INT carries it: round(deg * 1e7)."""
        return int(round(self.lat_deg * 1e7))

    @property
    def lon_e7(self) -> int:
        return int(round(self.lon_deg * 1e7))

    def has_nan(self) -> bool:
        return any(math.isnan(v) for v in (*self.params, self.lat_deg, self.lon_deg, self.alt_m))


def _shown(v) -> str:
    if isinstance(v, float) and math.isnan(v):
        return "NaN (null)"
    return repr(v)


def item_problem(item: MissionItem) -> Optional[tuple[str, str]]:
    """The first field of ``item`` that no MISSION_ITEM_INT can carry (or no autopilot accepts), as
    ``(field name, what is wrong)``, or None when it can be sent.

    The rules are the wire's: ``command`` uint16, ``frame`` uint8, params 1-4 float32 (NaN allowed:
    PX4 uses it for "unchanged"), latitude/longitude int32 degrees x 1e7 (so finite, and in a
    global frame -90..90 / -180..180), altitude float32, finite for a NAV_* command.
    """
    for name, hi in (("command", 65535), ("frame", 255)):
        v = getattr(item, name)
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= hi:
            return name, f"got {_shown(v)}, must be a whole number 0..{hi}"
    for name in ("param1", "param2", "param3", "param4"):
        v = getattr(item, name)
        if not _is_real(v) or not (math.isnan(v) or abs(v) <= FLOAT32_MAX):
            return name, f"got {_shown(v)}, must be a number (or null) within float32 range"
    in_global = item.frame in GLOBAL_FRAMES
    for name, limit in (("lat_deg", 90.0), ("lon_deg", 180.0)):
        v = getattr(item, name)
        word = FIELD_NAMES[name]
        if not _is_real(v) or not math.isfinite(v):
            return name, f"got {_shown(v)}, a {word} must be a number"
        if in_global and abs(v) > limit:
            return name, f"got {v!r}, must be -{limit:g}..{limit:g} degrees"
        scaled = v * 1e7
        if not math.isfinite(scaled) or abs(scaled) > INT32_MAX + 1 or not -INT32_MAX - 1 <= round(scaled) <= INT32_MAX:
            return name, f"got {v!r}, does not fit MISSION_ITEM_INT (|value| <= 214.748 degrees)"
    v = item.alt_m
    nav = 0 < item.command < NAV_COMMAND_END
    if not _is_real(v) or math.isinf(v) or (math.isnan(v) and nav) or abs(v) > FLOAT32_MAX:
        what = "a number" if nav else "a number (or null)"
        return "alt_m", f"got {_shown(v)}, must be {what} within float32 range"
    for name in ("autocontinue", "current"):
        if not isinstance(getattr(item, name), bool):
            return name, f"got {_shown(getattr(item, name))}, must be true or false"
    return None


def _is_real(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_items(mission: "Mission", where: str = "mission") -> None:
    """:class:`~loiterpath.errors.InputError` naming the first item and field of ``mission`` that
    cannot be sent (see :func:`item_problem`): ``"<where>: item 3 latitude: got NaN ..."``."""
    from ..errors import InputError

    for i, item in enumerate(mission.items):
        bad = item_problem(item)
        if bad is not None:
            raise InputError(f"{where}: item {i} {FIELD_NAMES[bad[0]]}: {bad[1]}")


def _num(v: float):
    """JSON has no NaN: write NaN (legal in some params) as null."""
    return None if math.isnan(v) else v


def _float(v) -> float:
    """A param as JSON holds it: a number, or null for NaN."""
    return math.nan if v is None else _real(v)


@dataclass(frozen=True)
class Mission:
    """An ordered mission for one autopilot family.

    For ``autopilot == "ardupilot"`` item 0 is the home placeholder (ArduPilot stores home at seq 0
    and ignores an uploaded item 0); for ``"px4"`` there is no home item.
    """

    items: tuple[MissionItem, ...]
    autopilot: str = "ardupilot"

    def __post_init__(self) -> None:
        if self.autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be one of {AUTOPILOTS}, got {self.autopilot!r}")
        object.__setattr__(self, "items", tuple(self.items))

    @property
    def has_home(self) -> bool:
        return self.autopilot == "ardupilot"

    @property
    def nav_items(self) -> tuple[MissionItem, ...]:
        """The items after the home placeholder (all items for PX4)."""
        return self.items[1:] if self.has_home else self.items

    def __len__(self) -> int:
        return len(self.items)

    def __iter__(self) -> Iterator[MissionItem]:
        return iter(self.items)

    def to_dict(self) -> dict:
        return {
            "autopilot": self.autopilot,
            "items": [
                {
                    "command": it.command, "frame": it.frame,
                    "params": [_num(v) for v in it.params],
                    "lat_deg": it.lat_deg, "lon_deg": it.lon_deg, "alt_m": it.alt_m,
                    "autocontinue": it.autocontinue, "current": it.current,
                }
                for it in self.items
            ],
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Mission":
        """The Mission of :meth:`to_dict`; ValueError naming the item and field that is malformed."""
        try:
            raw = d["items"]
            if not isinstance(raw, list):
                raise TypeError("items must be a list")
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed mission description: {exc}") from exc
        items = []
        for i, it in enumerate(raw):
            field = "params"
            try:
                params = it["params"]
                if not isinstance(params, list) or len(params) != 4:
                    raise TypeError("must be a list of 4 numbers (or nulls)")
                kw = {}
                for field, key, conv in (("command", "command", _whole), ("frame", "frame", _whole),
                                         ("params[0]", 0, _float), ("params[1]", 1, _float),
                                         ("params[2]", 2, _float), ("params[3]", 3, _float),
                                         ("lat_deg", "lat_deg", _real), ("lon_deg", "lon_deg", _real),
                                         ("alt_m", "alt_m", _real)):
                    kw[field] = conv(params[key] if isinstance(key, int) else it[key])
                field = "autocontinue/current"
                items.append(MissionItem(
                    command=kw["command"], frame=kw["frame"], param1=kw["params[0]"], param2=kw["params[1]"],
                    param3=kw["params[2]"], param4=kw["params[3]"], lat_deg=kw["lat_deg"], lon_deg=kw["lon_deg"],
                    alt_m=kw["alt_m"], autocontinue=_flag(it.get("autocontinue", True)),
                    current=_flag(it.get("current", False))))
            except KeyError as exc:
                raise ValueError(f"malformed mission description: item {i}: missing {exc}") from exc
            except (TypeError, ValueError) as exc:
                raise ValueError(f"malformed mission description: item {i} {field}: {exc}") from exc
        return cls(items=tuple(items), autopilot=str(d.get("autopilot", "ardupilot")))


def _whole(v) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not float(v).is_integer():
        raise TypeError(f"got {v!r}, must be a whole number")
    return int(v)


def _real(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(f"got {v!r}, must be a number")
    return float(v)


def _flag(v) -> bool:
    if not isinstance(v, bool):
        raise TypeError(f"got {v!r}, must be true or false")
    return v
