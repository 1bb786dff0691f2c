"""GeoJSON (RFC 7946) FeatureCollection of a Plan, for looking at the route on a map.

Features (``properties.kind`` says which): ``route`` LineString (the continuous path sampled every
few metres, see :func:`loiterpath.files._shapes.path_step`), ``target_circle`` Polygon (the circle
the aircraft is expected to fly, closed counter-clockwise ring), ``start`` and ``sensor`` Points,
and one Point per mission item with a position (``home`` / ``mission_item``: seq, command and its
name, frame, alt_m above home, params). Positions are [lon, lat] in degrees (WGS84), 7 decimals;
altitudes go in properties, not as a third coordinate (RFC 7946 heights are above the ellipsoid).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..atomic import write_text_atomic
from ..mission.plan import Plan
from ._shapes import finite_or_none, point_properties, shapes


def to_dict(plan: Plan) -> dict:
    """The FeatureCollection for ``plan``."""
    sh = shapes(plan)
    feats = [
        {"type": "Feature", "geometry": {"type": "LineString", "coordinates": [list(c) for c in sh.route]},
         "properties": {"kind": "route", "word": plan.path.word, "length_m": plan.path.length,
                        "turn_radius_m": plan.path.turn_radius, "encoding": plan.encoding}},
        {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[list(c) for c in sh.circle]]},
         "properties": {"kind": "target_circle", "radius_m": plan.circle_radius_m,
                        "commanded_radius_m": plan.commanded_radius_m, "direction": plan.direction,
                        "alt_m": plan.loiter_alt_m, "turns": plan.turns}},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": list(sh.start)},
         "properties": {"kind": "start", "alt_m": plan.start_alt_m, "heading_deg": plan.start_heading_deg}},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": list(sh.sensor)},
         "properties": {"kind": "sensor"}},
    ]
    for p in sh.points:
        feats.append({"type": "Feature",
                      "geometry": {"type": "Point", "coordinates": [round(p.item.lon_deg, 7), round(p.item.lat_deg, 7)]},
                      "properties": point_properties(p)})
    return {"type": "FeatureCollection", "features": feats}


def dumps(plan: Plan) -> str:
    """The GeoJSON text (no NaN tokens)."""
    return json.dumps(finite_or_none(to_dict(plan)), allow_nan=False) + "\n"


def write_geojson(plan: Plan, path: str | os.PathLike) -> Path:
    """Write the route of ``plan`` as GeoJSON at ``path``, atomically. Returns the path."""
    return write_text_atomic(path, dumps(plan))
