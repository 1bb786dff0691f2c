"""QGroundControl ``.plan`` files (JSON): mission version 2 with SimpleItems, empty fence and rally.

What is written (what QGroundControl writes and MAVSDK's importer reads):

- top level ``fileType "Plan"``, ``version 1``, ``groundStation``, ``mission``, ``geoFence``
  (version 2, no polygons/circles) and ``rallyPoints`` (version 2, no points);
- ``mission``: ``version 2``, ``firmwareType`` 3 (ArduPilot) or 12 (PX4), ``vehicleType`` 1 (fixed
  wing), ``cruiseSpeed``/``hoverSpeed`` (m/s), ``globalPlanAltitudeMode`` 1 (relative to home),
  ``plannedHomePosition`` [lat, lon, alt AMSL] and ``items``;
- home is not an item: for ArduPilot it is the Mission's item 0 (its position goes to
  ``plannedHomePosition``); for PX4 it is the ``home`` argument (``[0, 0, 0]`` when unknown);
- each item a ``SimpleItem``: ``command``, ``frame``, ``params`` (7: p1-p4, lat deg, lon deg, alt m;
  NaN written as ``null``), ``autoContinue``, ``doJumpId`` (1, 2, ... in order), ``Altitude``,
  ``AltitudeMode`` (1 relative, 2 AMSL, 4 terrain frame), ``AMSLAltAboveTerrain``.

Frames are written in QGroundControl's numbering (``_INT`` frames 5/6/11 as 0/3/10, the frame
QGC itself saves) and read back as loiterpath's ``_INT`` numbers (0/3/10 -> 5/6/11); other frames
pass through unchanged. Reading gives an ArduPilot mission's item 0 as the home placeholder the
planner writes (and a vehicle returns): ``NAV_WAYPOINT``, ``MAV_FRAME_GLOBAL`` (AMSL), params 0,
``current`` set, at ``plannedHomePosition``.

Round trip: JSON keeps float64 exactly, so params, positions and flags come back equal; not kept
are the items' ``current`` flags (read as False) and anything of the home item but its position.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Optional

from ..atomic import write_text_atomic
from ..errors import InputError
from ..mission.items import (
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_AUTOPILOT_PX4,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT,
    MAV_TYPE_FIXED_WING,
    NON_INT_FRAME,
    Mission,
    MissionItem,
    item_problem,
)
from ._text import read_text

ALT_MODE_RELATIVE = 1  # QGC AltitudeMode values
ALT_MODE_AMSL = 2
ALT_MODE_TERRAIN_FRAME = 4

_TO_QGC_FRAME = NON_INT_FRAME
_FROM_QGC_FRAME = {v: k for k, v in _TO_QGC_FRAME.items()}
_ALT_MODE = {
    MAV_FRAME_GLOBAL: ALT_MODE_AMSL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT: ALT_MODE_RELATIVE,
    MAV_FRAME_GLOBAL_TERRAIN_ALT: ALT_MODE_TERRAIN_FRAME,
}

DEFAULT_CRUISE_SPEED_MS = 15.0
DEFAULT_HOVER_SPEED_MS = 5.0


def _num(v: float) -> Optional[float]:
    """A JSON number, or None (null) for NaN; infinities are refused."""
    v = float(v)
    if math.isnan(v):
        return None
    if math.isinf(v):
        raise InputError(f"cannot write an infinite value ({v}) to a .plan file")
    return v


def _simple_item(item: MissionItem, jump_id: int) -> dict:
    frame = _TO_QGC_FRAME.get(int(item.frame), int(item.frame))
    alt = _num(item.alt_m)
    return {
        "AMSLAltAboveTerrain": alt,
        "Altitude": alt,
        "AltitudeMode": _ALT_MODE.get(frame, ALT_MODE_RELATIVE),
        "autoContinue": bool(item.autocontinue),
        "command": int(item.command),
        "doJumpId": jump_id,
        "frame": frame,
        "params": [_num(item.param1), _num(item.param2), _num(item.param3), _num(item.param4),
                   _num(item.lat_deg), _num(item.lon_deg), alt],
        "type": "SimpleItem",
    }


def to_dict(mission: Mission, home: Optional[tuple[float, float, float]] = None,
            cruise_speed_ms: float = DEFAULT_CRUISE_SPEED_MS,
            hover_speed_ms: float = DEFAULT_HOVER_SPEED_MS) -> dict:
    """The .plan document for ``mission``; ``home`` (lat, lon, alt AMSL) is used for PX4 only."""
    if mission.has_home and mission.items:
        h = mission.items[0]
        planned_home = [h.lat_deg, h.lon_deg, h.alt_m]
    else:
        planned_home = list(home) if home is not None else [0.0, 0.0, 0.0]
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "loiterpath",
        "mission": {
            "cruiseSpeed": _num(cruise_speed_ms),
            "firmwareType": MAV_AUTOPILOT_ARDUPILOTMEGA if mission.autopilot == "ardupilot" else MAV_AUTOPILOT_PX4,
            "globalPlanAltitudeMode": ALT_MODE_RELATIVE,
            "hoverSpeed": _num(hover_speed_ms),
            "items": [_simple_item(it, i + 1) for i, it in enumerate(mission.nav_items)],
            "plannedHomePosition": [_num(v) for v in planned_home],
            "vehicleType": MAV_TYPE_FIXED_WING,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


def dumps(mission: Mission, home: Optional[tuple[float, float, float]] = None, **speeds: float) -> str:
    """The .plan text (indented JSON, no NaN tokens)."""
    return json.dumps(to_dict(mission, home, **speeds), indent=4, allow_nan=False) + "\n"


def write_qgc_plan(mission: Mission, path: str | os.PathLike,
                   home: Optional[tuple[float, float, float]] = None, **speeds: float) -> Path:
    """Write ``mission`` as a QGroundControl .plan at ``path``, atomically. Returns the path."""
    return write_text_atomic(path, dumps(mission, home, **speeds))


#: MissionItem field -> where it is in a SimpleItem (params 5-7 are the position).
_ITEM_KEYS = {
    "command": "command", "frame": "frame", "param1": "params[0]", "param2": "params[1]",
    "param3": "params[2]", "param4": "params[3]", "lat_deg": "params[4] (latitude)",
    "lon_deg": "params[5] (longitude)", "alt_m": "params[6] (altitude)", "autocontinue": "autoContinue",
}
_HOME_KEYS = {"lat_deg": "plannedHomePosition[0] (latitude)", "lon_deg": "plannedHomePosition[1] (longitude)",
              "alt_m": "plannedHomePosition[2] (altitude)"}


def _float(v: Any, where: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{where}: got {v!r}, expected a number or null")
    return float(v)


def _whole(v: Any, where: str, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not float(v).is_integer() or not 0 <= v <= hi:
        raise InputError(f"{where}: got {v!r}, must be a whole number 0..{hi}")
    return int(v)


def _checked(item: MissionItem, where: str, keys: dict) -> MissionItem:
    bad = item_problem(item)
    if bad is not None:
        raise InputError(f"{where}.{keys.get(bad[0], bad[0])}: {bad[1]}" if where.endswith("]")
                         else f"{where}: {keys.get(bad[0], bad[0])}: {bad[1]}")
    return item


def from_dict(doc: Any, source: str = "plan", autopilot: Optional[str] = None) -> Mission:
    """A :class:`Mission` from a parsed .plan document; ``source`` names it in errors.

    ``autopilot`` overrides the file's ``firmwareType`` (3 -> ArduPilot, 12 -> PX4; others are
    read as ArduPilot). Any item that is not a SimpleItem (survey, corridor, ...) is refused: its
    mission items are not in the file, and dropping it would change the mission.
    """
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise InputError(f"{source}: not a QGroundControl plan (fileType must be \"Plan\")")
    if doc.get("version") != 1:
        raise InputError(f"{source}: unsupported .plan version {doc.get('version')!r} (reads 1)")
    m = doc.get("mission")
    if not isinstance(m, dict):
        raise InputError(f"{source}: no \"mission\" object")
    if m.get("version") != 2:
        raise InputError(f"{source}: unsupported mission version {m.get('version')!r} (reads 2)")
    if autopilot is None:
        autopilot = "px4" if m.get("firmwareType") == MAV_AUTOPILOT_PX4 else "ardupilot"
    if autopilot not in ("ardupilot", "px4"):
        raise InputError(f"autopilot must be 'ardupilot' or 'px4', got {autopilot!r}")
    raw_items = m.get("items", [])
    if not isinstance(raw_items, list):
        raise InputError(f"{source}: mission.items must be a list")
    items: list[MissionItem] = []
    for i, it in enumerate(raw_items):
        where = f"{source}: mission.items[{i}]"
        if not isinstance(it, dict):
            raise InputError(f"{where}: not an object")
        if it.get("type") != "SimpleItem":
            kind = it.get("complexItemType", it.get("type"))
            raise InputError(f"{where}: {kind!r} items are not supported (only SimpleItem); "
                             "convert it to simple waypoints in QGroundControl first")
        for key in ("command", "frame", "params"):
            if key not in it:
                raise InputError(f"{where}: missing \"{key}\"")
        params = it["params"]
        if not isinstance(params, list) or len(params) != 7:
            raise InputError(f"{where}.params: must be a list of 7 numbers (or nulls), got {params!r}")
        keys = ("param1", "param2", "param3", "param4", "lat_deg", "lon_deg", "alt_m")
        p = [_float(v, f"{where}.{_ITEM_KEYS[k]}") for k, v in zip(keys, params)]
        command = _whole(it["command"], f"{where}.command", 65535)
        frame = _whole(it["frame"], f"{where}.frame", 255)
        auto = it.get("autoContinue", True)
        if not isinstance(auto, bool):
            raise InputError(f"{where}.autoContinue: got {auto!r}, must be true or false")
        items.append(_checked(MissionItem(
            command=command, frame=_FROM_QGC_FRAME.get(frame, frame),
            param1=p[0], param2=p[1], param3=p[2], param4=p[3],
            lat_deg=p[4], lon_deg=p[5], alt_m=p[6],
            autocontinue=auto, current=False,
        ), where, _ITEM_KEYS))
    if autopilot == "ardupilot":
        hp = m.get("plannedHomePosition", [0.0, 0.0, 0.0])
        if not isinstance(hp, list) or len(hp) != 3:
            raise InputError(f"{source}: plannedHomePosition must be [lat, lon, alt], got {hp!r}")
        h = [_float(v, f"{source}: {key}") for v, key in zip(hp, _HOME_KEYS.values())]
        items.insert(0, _checked(MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=MAV_FRAME_GLOBAL,
                                             lat_deg=h[0], lon_deg=h[1], alt_m=h[2], current=True),
                                 source, _HOME_KEYS))
    return Mission(items=tuple(items), autopilot=autopilot)


def read_qgc_plan(path: str | os.PathLike, autopilot: Optional[str] = None) -> Mission:
    """Read a QGroundControl .plan file into a :class:`Mission` (see :func:`from_dict`)."""
    text = read_text(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from exc
    return from_dict(doc, source=str(path), autopilot=autopilot)
