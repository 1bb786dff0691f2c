"""Mission items as the autopilot stores them, independent of files and links.

Positions are WGS84 degrees and metres; ``frame`` and ``command`` are MAVLink numbers. The item's
sequence number is its index in :attr:`Mission.items`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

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


def _num(v: float):
    """JSON has no NaN: write NaN (legal in some params) as null."""
    return None if math.isnan(v) else v


def _float(v) -> float:
    return math.nan if v is None else float(v)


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
        try:
            items = tuple(
                MissionItem(
                    command=int(it["command"]), frame=int(it["frame"]),
                    param1=_float(it["params"][0]), param2=_float(it["params"][1]),
                    param3=_float(it["params"][2]), param4=_float(it["params"][3]),
                    lat_deg=float(it["lat_deg"]), lon_deg=float(it["lon_deg"]), alt_m=float(it["alt_m"]),
                    autocontinue=bool(it.get("autocontinue", True)), current=bool(it.get("current", False)),
                )
                for it in d["items"]
            )
            return cls(items=items, autopilot=str(d.get("autopilot", "ardupilot")))
        except (KeyError, TypeError, IndexError) as exc:
            raise ValueError(f"malformed mission description: {exc}") from exc
