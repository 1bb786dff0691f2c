"""Mission and route files; the format comes from the file suffix.

====================  =====================================  ===================  ==========
suffix                format                                 writes from          reads back
====================  =====================================  ===================  ==========
``.waypoints``        QGC WPL 110 (through pymavlink.mavwp)  Plan or Mission      Mission
``.plan``             QGroundControl plan (JSON)             Plan or Mission      Mission
``.geojson``          GeoJSON route (RFC 7946)               Plan                 --
``.kml``              KML 2.2 route (Google Earth)           Plan                 --
``.json``             the loiterpath Plan itself             Plan                 Plan, Mission
``.png``              a picture of the route (matplotlib)    Plan                 --
====================  =====================================  ===================  ==========

Every write is atomic (temporary file + rename): a file is written whole or not at all. Suffixes are
matched case-insensitively. Bad input raises :class:`~loiterpath.errors.InputError` naming the file.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional, Union

from ..errors import InputError
from ..mission.items import Mission
from ..mission.plan import Plan
from . import geojson, kml, plan_json, qgc_plan, route_png, wpl

#: Suffix -> format name.
FORMATS = {
    ".waypoints": "waypoints",
    ".plan": "qgc-plan",
    ".geojson": "geojson",
    ".kml": "kml",
    ".json": "plan-json",
    ".png": "png",
}
SUFFIXES: tuple[str, ...] = tuple(FORMATS)
#: Suffixes a bare Mission can be written to, and read back from.
MISSION_SUFFIXES: tuple[str, ...] = (".waypoints", ".plan", ".json")

__all__ = [
    "FORMATS", "SUFFIXES", "MISSION_SUFFIXES", "format_of", "check_output_path", "check_mission_output_path", "write",
    "read_mission", "read_plan",
]


def format_of(path: Union[str, os.PathLike]) -> str:
    """Format name for ``path``'s suffix; :class:`InputError` for an unknown one."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        shown = suffix or "no suffix"
        raise InputError(f"{path}: unknown output format ({shown}); use one of {', '.join(SUFFIXES)}")
    return FORMATS[suffix]


def _mission_format(path: Union[str, os.PathLike], verb: str) -> str:
    """The format of a mission file to ``verb`` ("read"/"write"), or InputError listing the suffixes."""
    suffix = Path(path).suffix.lower()
    allowed = MISSION_SUFFIXES if verb == "read" else MISSION_SUFFIXES[:2]
    if suffix in allowed:
        return FORMATS[suffix]
    use = f"use {', '.join(allowed)}" if verb == "read" else "a mission is written as .waypoints or .plan"
    if suffix not in FORMATS:
        raise InputError(f"{path}: unknown mission file format ({suffix or 'no suffix'}); {use}")
    if verb == "read":
        raise InputError(f"{path}: a {FORMATS[suffix]} file holds no mission to read; {use}")
    raise InputError(f"{path}: a {FORMATS[suffix]} file needs a plan, not only a mission; {use}")


def check_mission_output_path(path: Union[str, os.PathLike]) -> Path:
    """:func:`check_output_path` for a bare Mission (a download): only ``.waypoints`` or ``.plan``."""
    _mission_format(path, "write")
    return check_output_path(path)


def check_output_path(path: Union[str, os.PathLike]) -> Path:
    """Validate an output path without writing anything: known suffix, existing writable folder,
    not a folder itself. Returns it as a :class:`Path`; raises :class:`InputError` otherwise."""
    target = Path(path)
    format_of(target)
    if target.is_dir():
        raise InputError(f"cannot write {target}: it is a folder")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"cannot write {target}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"cannot write {target}: folder {folder} is not writable")
    return target


def write(obj: Union[Plan, Mission], path: Union[str, os.PathLike]) -> Path:
    """Write ``obj`` (a Plan, or a Mission for ``.waypoints``/``.plan``) to ``path`` in the format
    of its suffix, atomically. Everything is checked before anything is written. Returns the path.

    From a Plan the mission formats use ``plan.mission``, ``plan.home`` (the home line/position of
    a PX4 mission) and ``plan.airspeed_ms`` (.plan cruiseSpeed). Raises :class:`InputError` for
    a bad path or object; an ``OSError`` from the write itself (e.g. disk full) propagates, and
    the old file, if any, is still in place.
    """
    target = check_output_path(path)
    fmt = format_of(target)
    if isinstance(obj, Plan):
        plan: Optional[Plan] = obj
        mission = obj.mission
        home = obj.home
    elif isinstance(obj, Mission):
        plan, mission, home = None, obj, None
    else:
        raise InputError(f"cannot write {type(obj).__name__} to {target}: expected a Plan or a Mission")
    if plan is None and fmt not in ("waypoints", "qgc-plan"):
        raise InputError(f"cannot write {target}: a {fmt} file needs a Plan, not only a Mission")
    if fmt == "waypoints":
        return wpl.write_waypoints(mission, target, home=home)
    if fmt == "qgc-plan":
        speeds = {"cruise_speed_ms": plan.airspeed_ms} if plan is not None else {}
        return qgc_plan.write_qgc_plan(mission, target, home=home, **speeds)
    assert plan is not None
    if fmt == "geojson":
        return geojson.write_geojson(plan, target)
    if fmt == "kml":
        return kml.write_kml(plan, target)
    if fmt == "png":
        return route_png.write_route_png(plan, target)
    return plan_json.write_plan_json(plan, target)


def read_mission(path: Union[str, os.PathLike], autopilot: Optional[str] = None) -> Mission:
    """Read a Mission from ``.waypoints``, ``.plan`` or a Plan ``.json``.

    ``autopilot`` ("ardupilot"/"px4"): for ``.waypoints`` it decides whether line 0 is kept as the
    home item (ArduPilot, the default) or dropped (PX4); for ``.plan`` it overrides firmwareType;
    for ``.json`` it must match the plan's mission when given.
    """
    fmt = _mission_format(path, "read")
    if fmt == "waypoints":
        return wpl.read_waypoints(path, autopilot=autopilot or "ardupilot")
    if fmt == "qgc-plan":
        return qgc_plan.read_qgc_plan(path, autopilot=autopilot)
    if fmt == "plan-json":
        from ..tour.export import is_tour_file, read_tour  # a tour's .json holds its mission too

        mission = read_tour(path).mission if is_tour_file(path) else plan_json.read_plan_json(path).mission
        if autopilot is not None and autopilot != mission.autopilot:
            raise InputError(f"{path}: the plan's mission is for {mission.autopilot}, not {autopilot}")
        return mission
    raise AssertionError(fmt)  # pragma: no cover  (_mission_format allows only these)


def read_plan(path: Union[str, os.PathLike]) -> Plan:
    """Read a Plan from its ``.json`` file."""
    suffix = Path(path).suffix.lower()
    if suffix != ".json":
        shown = f"a {FORMATS[suffix]} file" if suffix in FORMATS else f"unknown format ({suffix or 'no suffix'})"
        raise InputError(f"{path}: a plan is read from its .json file, not {shown}")
    return plan_json.read_plan_json(path)
