"""Shapes shared by the map formats (GeoJSON, KML): route, circle, mission points, in lat/lon degrees."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from pymavlink import mavutil

from ..geo import LocalFrame
from ..mission.items import MissionItem
from ..mission.plan import Plan

#: Arc length between route samples: at most this (m), and at most turn_radius / 10, which keeps
#: the chord sagitta below turn_radius / 800 (0.125 m at 100 m).
MAX_PATH_STEP_M = 5.0
#: Vertices of the target circle polygon (chord sagitta r * (1 - cos(pi/n)): 0.1 % of r at 72).
CIRCLE_VERTICES = 72
#: Decimal places of degrees written (1e-7 deg ~ 1 cm), as MAVLink's degE7.
COORD_DECIMALS = 7


def command_name(command: int) -> str:
    """``MAV_CMD_...`` name of a command number (``MAV_CMD_<n>`` when pymavlink does not know it)."""
    entry = mavutil.mavlink.enums.get("MAV_CMD", {}).get(int(command))
    return entry.name if entry is not None else f"MAV_CMD_{int(command)}"


def frame_name(frame: int) -> str:
    entry = mavutil.mavlink.enums.get("MAV_FRAME", {}).get(int(frame))
    return entry.name if entry is not None else f"MAV_FRAME_{int(frame)}"


def _round(v: float) -> float:
    return round(float(v), COORD_DECIMALS)


@dataclass(frozen=True)
class MapPoint:
    """A mission item drawn on the map: ``seq`` in the mission, ``role`` "home" or "item"."""

    seq: int
    role: str
    item: MissionItem


@dataclass(frozen=True)
class MapShapes:
    """Everything a map shows, lon/lat in degrees (RFC 7946 order: lon first)."""

    route: tuple[tuple[float, float], ...]
    circle: tuple[tuple[float, float], ...]  # closed ring, counter-clockwise
    start: tuple[float, float]
    sensor: tuple[float, float]
    points: tuple[MapPoint, ...]


def has_position(item: MissionItem) -> bool:
    """True when the item has a real position (finite, and not the 0,0 'no position' marker)."""
    lat, lon = item.lat_deg, item.lon_deg
    return math.isfinite(lat) and math.isfinite(lon) and not (lat == 0.0 and lon == 0.0)


def path_step(plan: Plan) -> float:
    """Route sampling step (m) for ``plan``."""
    return max(min(MAX_PATH_STEP_M, plan.path.turn_radius / 10.0), 1e-3)


def shapes(plan: Plan, step_m: Optional[float] = None) -> MapShapes:
    """Route (sampled every ``step_m`` metres, default :func:`path_step`), circle and points."""
    frame = LocalFrame(plan.origin_lat, plan.origin_lon)
    poses = plan.path.sample(step_m or path_step(plan))
    lat, lon = frame.to_geodetic(poses[:, 0], poses[:, 1])
    route = tuple((_round(a), _round(b)) for a, b in zip(np.atleast_1d(lon), np.atleast_1d(lat)))
    ang = np.linspace(0.0, 2.0 * math.pi, CIRCLE_VERTICES, endpoint=False)
    r = plan.circle_radius_m
    clat, clon = frame.to_geodetic(r * np.cos(ang), r * np.sin(ang))
    ring = [(_round(a), _round(b)) for a, b in zip(clon, clat)]
    ring.append(ring[0])
    pts = []
    mission = plan.mission
    for seq, item in enumerate(mission.items):
        role = "home" if (seq == 0 and mission.has_home) else "item"
        if has_position(item):
            pts.append(MapPoint(seq, role, item))
    return MapShapes(
        route=route, circle=tuple(ring),
        start=(_round(plan.start_lon), _round(plan.start_lat)),
        sensor=(_round(plan.origin_lon), _round(plan.origin_lat)),
        points=tuple(pts),
    )


def finite_or_none(obj):
    """``obj`` with every non-finite float replaced by None, recursively (for strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    return obj


def point_properties(p: MapPoint) -> dict:
    """Properties of a mission point (JSON-ready; NaN as None)."""
    it = p.item

    def num(v: float):
        return None if not math.isfinite(v) else float(v)

    return {
        "kind": p.role if p.role == "home" else "mission_item",
        "seq": p.seq,
        "command": int(it.command),
        "command_name": command_name(it.command),
        "frame": int(it.frame),
        "frame_name": frame_name(it.frame),
        "alt_m": num(it.alt_m),
        "params": [num(v) for v in it.params],
    }
