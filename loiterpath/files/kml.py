"""KML 2.2 document of a Plan for Google Earth: route LineString, circle Polygon, Placemarks.

Same content as the GeoJSON export (:mod:`loiterpath.files.geojson`): the route sampled every few
metres, the target circle (closed ring), start, sensor and one Placemark per mission item with a
position. Coordinates are ``lon,lat`` (degrees, 7 decimals) and clamped to the ground: mission
altitudes are above home, which KML cannot express, so they go in each Placemark's description.
Built with ElementTree (text is escaped), namespace ``http://www.opengis.net/kml/2.2``.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

from ..atomic import write_bytes_atomic
from ..mission.plan import Plan
from ._shapes import command_name, shapes

KML_NS = "http://www.opengis.net/kml/2.2"


def _coords(points) -> str:
    return " ".join(f"{lon:.7f},{lat:.7f}" for lon, lat in points)


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib: str) -> ET.Element:
    el = ET.SubElement(parent, tag, attrib)
    if text is not None:
        el.text = text
    return el


def _style(doc: ET.Element, ident: str, line_color: str, width: str, poly_color: str | None = None) -> None:
    st = _sub(doc, "Style", id=ident)
    ls = _sub(st, "LineStyle")
    _sub(ls, "color", line_color)
    _sub(ls, "width", width)
    if poly_color is not None:
        ps = _sub(st, "PolyStyle")
        _sub(ps, "color", poly_color)


def _placemark(doc: ET.Element, name: str, description: str, style: str | None = None) -> ET.Element:
    pm = _sub(doc, "Placemark")
    _sub(pm, "name", name)
    _sub(pm, "description", description)
    if style:
        _sub(pm, "styleUrl", f"#{style}")
    return pm


def _point(pm: ET.Element, lon: float, lat: float) -> None:
    pt = _sub(pm, "Point")
    _sub(pt, "altitudeMode", "clampToGround")
    _sub(pt, "coordinates", _coords([(lon, lat)]))


def to_element(plan: Plan) -> ET.Element:
    """The ``<kml>`` element for ``plan``."""
    sh = shapes(plan)
    root = ET.Element("kml", xmlns=KML_NS)
    doc = _sub(root, "Document")
    _sub(doc, "name", f"loiterpath route ({plan.path.word or 'empty'}, {plan.path.length:.0f} m)")
    _style(doc, "route", "ff0000ff", "3")  # aabbggrr: red
    _style(doc, "circle", "ffff0000", "2", "33ff0000")  # blue, translucent fill

    pm = _placemark(doc, "route", f"Dubins path {plan.path.word}, {plan.path.length:.1f} m, "
                    f"turn radius {plan.path.turn_radius:.1f} m, encoding {plan.encoding}", "route")
    ls = _sub(pm, "LineString")
    _sub(ls, "tessellate", "1")
    _sub(ls, "altitudeMode", "clampToGround")
    _sub(ls, "coordinates", _coords(sh.route))

    pm = _placemark(doc, "target circle", f"radius {plan.circle_radius_m:.1f} m (commanded "
                    f"{plan.commanded_radius_m:.1f} m), {plan.direction}, {plan.turns:g} turns at "
                    f"{plan.loiter_alt_m:.1f} m above home", "circle")
    poly = _sub(pm, "Polygon")
    _sub(poly, "tessellate", "1")
    _sub(poly, "altitudeMode", "clampToGround")
    ring = _sub(_sub(poly, "outerBoundaryIs"), "LinearRing")
    _sub(ring, "coordinates", _coords(sh.circle))

    pm = _placemark(doc, "start", f"altitude {plan.start_alt_m:.1f} m, heading {plan.start_heading_deg:.1f} deg")
    _point(pm, *sh.start)
    pm = _placemark(doc, "sensor", "loiter centre")
    _point(pm, *sh.sensor)
    for p in sh.points:
        it = p.item
        name = "home" if p.role == "home" else f"{p.seq} {command_name(it.command).removeprefix('MAV_CMD_')}"
        desc = (f"seq {p.seq}, {command_name(it.command)} ({it.command}), frame {it.frame}, "
                f"alt {it.alt_m:.1f} m, params {', '.join(f'{v:g}' for v in it.params)}")
        pm = _placemark(doc, name, desc)
        _point(pm, it.lon_deg, it.lat_deg)
    return root


def dumps(plan: Plan) -> bytes:
    """The KML document as UTF-8 bytes with an XML declaration."""
    root = to_element(plan)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def write_kml(plan: Plan, path: str | os.PathLike) -> Path:
    """Write the route of ``plan`` as KML at ``path``, atomically. Returns the path."""
    return write_bytes_atomic(path, dumps(plan))
