"""QGC WPL 110 ``.waypoints`` files, written and read through :class:`pymavlink.mavwp.MAVWPLoader`.

Layout: first line ``QGC WPL 110``, then one item a line, 12 tab-separated fields
``seq current frame command p1 p2 p3 p4 lat lon alt autocontinue``. Line 0 is home.

- ArduPilot: line 0 is the Mission's own item 0 (the home placeholder), so every item is written
  as it is.
- PX4 (no home item in the mission): QGC WPL always has a home line, and QGroundControl treats the
  first line as the planned home, so a PX4 mission is written with an extra line 0 holding the home
  position (``home`` = lat, lon, alt AMSL, frame 0 ``MAV_FRAME_GLOBAL``; ``(0, 0, 0)`` when
  unknown). Reading a file as PX4 drops line 0.

Precision: ``MAVWPLoader.save`` formats every real number with ``%f``, i.e. 6 decimals. A read-back
value differs from the written one by at most :data:`TOLERANCE` (5e-7) plus float rounding: about
5.6 cm in latitude (lat_e7 may move by up to 5), 5e-7 m in altitude and 5e-7 in each param. NaN
and infinities survive (``nan``/``inf``). ``seq`` is the line order (MAVWPLoader renumbers).
"""

from __future__ import annotations

import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Optional

from pymavlink import mavutil, mavwp

from ..atomic import write_text_atomic
from ..errors import InputError
from ..mission.items import FIELD_NAMES, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, Mission, MissionItem, item_problem
from ._text import read_text

#: Largest |written - read| for any real field (lat/lon in degrees, alt in metres, params): %f.
TOLERANCE = 5e-7

HEADER = "QGC WPL 110"

#: The 12 tab-separated columns of a QGC WPL 110 line: (name, kind); kind "int" (whole number,
#: with its range) or "real".
COLUMNS = (
    ("seq", (0, 65535)), ("current", (0, 1)), ("frame", (0, 255)), ("command", (0, 65535)),
    ("param1", None), ("param2", None), ("param3", None), ("param4", None),
    ("latitude", None), ("longitude", None), ("altitude", None), ("autocontinue", (0, 1)),
)


def within_tolerance(a: float, b: float) -> bool:
    """True when ``b`` is ``a`` as a ``%f`` round trip can return it (NaN equals NaN)."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= TOLERANCE * (1 + 1e-9) + 4e-16 * max(abs(a), abs(b))


@contextmanager
def _mavwp_protocol_consistent():
    """Make pymavlink's two views of the MAVLink version agree while MAVWPLoader runs.

    MAVWPLoader chooses the MISSION_ITEM signature from ``os.environ['MAVLINK20']`` but builds the
    message from ``mavutil.mavlink``, the dialect module loaded at import (or by ``set_dialect``);
    code that sets the variable later leaves them disagreeing, and every load fails with a
    TypeError. For the duration of the call the variable follows the loaded module.
    """
    v2 = getattr(mavutil.mavlink, "WIRE_PROTOCOL_VERSION", "1.0") == "2.0"
    old = os.environ.get("MAVLINK20")
    if v2 and old is None:
        os.environ["MAVLINK20"] = "1"
    elif not v2 and old is not None:
        del os.environ["MAVLINK20"]
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MAVLINK20", None)
        else:
            os.environ["MAVLINK20"] = old


def _message(item: MissionItem, seq: int):
    """The MISSION_ITEM message MAVWPLoader stores for ``item`` (x = lat deg, y = lon deg)."""
    cls = mavutil.mavlink.MAVLink_mission_item_message
    fields = dict(
        target_system=0, target_component=0, seq=seq, frame=int(item.frame), command=int(item.command),
        current=int(bool(item.current)), autocontinue=int(bool(item.autocontinue)),
        param1=float(item.param1), param2=float(item.param2), param3=float(item.param3),
        param4=float(item.param4), x=float(item.lat_deg), y=float(item.lon_deg), z=float(item.alt_m),
    )
    if "mission_type" in getattr(cls, "fieldnames", ()):
        fields["mission_type"] = 0
    return cls(**fields)


def _home_item(home: Optional[tuple[float, float, float]]) -> MissionItem:
    lat, lon, alt = home if home is not None else (0.0, 0.0, 0.0)
    return MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=MAV_FRAME_GLOBAL,
                       lat_deg=float(lat), lon_deg=float(lon), alt_m=float(alt), current=True)


def dumps(mission: Mission, home: Optional[tuple[float, float, float]] = None) -> str:
    """The file text for ``mission`` as ``MAVWPLoader.save`` writes it.

    ``home`` (lat, lon, alt AMSL) is used only for a PX4 mission, as the extra line 0.
    """
    items = list(mission.items)
    if not mission.has_home:
        items.insert(0, _home_item(home))
    loader = mavwp.MAVWPLoader()
    for seq, item in enumerate(items):
        loader.add(_message(item, seq))
    # MAVWPLoader only saves to a named file: let it write into a private scratch folder, then
    # publish the text atomically.
    with tempfile.TemporaryDirectory(prefix="loiterpath-wpl-") as scratch:
        tmp = os.path.join(scratch, "mission.waypoints")
        with _mavwp_protocol_consistent():
            loader.save(tmp)
        with open(tmp, encoding="utf-8") as fh:
            return fh.read()


def write_waypoints(mission: Mission, path: str | os.PathLike,
                    home: Optional[tuple[float, float, float]] = None) -> Path:
    """Write ``mission`` as a QGC WPL 110 file at ``path``, atomically. Returns the path."""
    return write_text_atomic(path, dumps(mission, home))


def _check_lines(text: str, path) -> list[int]:
    """Check every item line of a QGC WPL 110 text column by column (MAVWPLoader's own errors do
    not say where); returns the item lines' numbers (1-based, the header is line 1)."""
    lines = []
    for n, line in enumerate(text.splitlines()[1:], start=2):
        if line.startswith("#") or not line.strip():
            continue
        fields = line.split()
        if len(fields) != len(COLUMNS):
            raise InputError(f"{path}: line {n}: {len(fields)} fields, a QGC WPL 110 item has {len(COLUMNS)} "
                             "(seq current frame command p1 p2 p3 p4 lat lon alt autocontinue)")
        for text_value, (name, whole) in zip(fields, COLUMNS):
            try:
                v = int(text_value) if whole else float(text_value)
            except ValueError:
                want = f"a whole number {whole[0]}..{whole[1]}" if whole else "a number"
                raise InputError(f"{path}: line {n} ({name}): got {text_value!r}, must be {want}") from None
            if whole and not whole[0] <= v <= whole[1]:
                raise InputError(f"{path}: line {n} ({name}): got {v}, must be a whole number {whole[0]}..{whole[1]}")
        lines.append(n)
    return lines


def read_waypoints(path: str | os.PathLike, autopilot: str = "ardupilot") -> Mission:
    """Read a QGC WPL file (110 or 100) through MAVWPLoader into a :class:`Mission`.

    ``autopilot="px4"`` drops line 0 (home). Raises :class:`InputError` naming the file when it
    cannot be read or is not a waypoint file, and the line and column of an item no vehicle could
    be sent (see :func:`loiterpath.mission.items.item_problem`).
    """
    if autopilot not in ("ardupilot", "px4"):
        raise InputError(f"autopilot must be 'ardupilot' or 'px4', got {autopilot!r}")
    text = read_text(path)
    item_lines = _check_lines(text, path) if text.split("\n", 1)[0].strip() == HEADER else None
    loader = mavwp.MAVWPLoader()
    try:
        with _mavwp_protocol_consistent():
            loader.load(str(path))
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from exc
    except (mavwp.MAVWPError, ValueError, IndexError, TypeError) as exc:
        detail = getattr(exc, "message", None) or str(exc)
        raise InputError(f"{path}: not a valid QGC WPL waypoint file ({detail})") from exc
    items = []
    for i in range(loader.count()):
        w = loader.wp(i)
        items.append(MissionItem(
            command=int(w.command), frame=int(w.frame),
            param1=float(w.param1), param2=float(w.param2), param3=float(w.param3), param4=float(w.param4),
            lat_deg=float(w.x), lon_deg=float(w.y), alt_m=float(w.z),
            autocontinue=bool(w.autocontinue), current=bool(w.current),
        ))
        bad = item_problem(items[-1])
        if bad is not None:
            where = f"line {item_lines[i]}" if item_lines and i < len(item_lines) else f"item {i}"
            raise InputError(f"{path}: {where} ({FIELD_NAMES[bad[0]]}): {bad[1]}")
    if autopilot == "px4" and items:
        items = items[1:]
    return Mission(items=tuple(items), autopilot=autopilot)
