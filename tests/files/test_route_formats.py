"""GeoJSON and KML are well formed, in lon/lat order and match the plan; the Plan JSON round-trips."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pyproj import Geod

from loiterpath import files
from loiterpath.errors import InputError
from loiterpath.files import plan_json
from loiterpath.geo import LocalFrame

GEOD = Geod(ellps="WGS84")
KML = "{http://www.opengis.net/kml/2.2}"


def _by_kind(doc):
    out = {}
    for f in doc["features"]:
        out.setdefault(f["properties"]["kind"], []).append(f)
    return out


def test_geojson_feature_collection(tmp_path, any_plan):
    plan = any_plan
    path = files.write(plan, tmp_path / "route.geojson")
    text = path.read_text()
    assert "NaN" not in text
    doc = json.loads(text)
    assert doc["type"] == "FeatureCollection"
    kinds = _by_kind(doc)
    route = kinds["route"][0]["geometry"]
    assert route["type"] == "LineString"
    coords = np.array(route["coordinates"])
    # lon, lat order: this site is at lat 47.4, lon 8.5
    assert np.all(np.abs(coords[:, 0] - plan.origin_lon) < 0.1) and np.all(np.abs(coords[:, 1] - plan.origin_lat) < 0.1)
    assert coords[0] == pytest.approx([plan.start_lon, plan.start_lat], abs=1e-7)
    # finely sampled: the polyline length equals the path length within the chord error
    _, _, d = GEOD.inv(coords[:-1, 0], coords[:-1, 1], coords[1:, 0], coords[1:, 1])
    assert np.sum(d) == pytest.approx(plan.path.length, rel=1e-3)
    assert np.max(d) <= 5.0 + 0.05
    # the route ends on the target circle? It ends at the path end: check against the local frame
    frame = LocalFrame(plan.origin_lat, plan.origin_lon)
    x, y = frame.to_local(coords[-1, 1], coords[-1, 0])
    assert (x, y) == pytest.approx(plan.path.end[:2], abs=0.02)

    ring = kinds["target_circle"][0]["geometry"]
    assert ring["type"] == "Polygon"
    pts = np.array(ring["coordinates"][0])
    assert len(pts) >= 4 and list(pts[0]) == list(pts[-1])  # closed
    _, _, r = GEOD.inv(np.full(len(pts), plan.origin_lon), np.full(len(pts), plan.origin_lat), pts[:, 0], pts[:, 1])
    assert r == pytest.approx(np.full(len(pts), plan.circle_radius_m), abs=0.02)
    # RFC 7946: exterior ring counter-clockwise (positive shoelace area in lon/lat)
    area = 0.5 * np.sum(pts[:-1, 0] * pts[1:, 1] - pts[1:, 0] * pts[:-1, 1])
    assert area > 0

    assert kinds["start"][0]["geometry"]["coordinates"] == pytest.approx([plan.start_lon, plan.start_lat], abs=1e-7)
    assert kinds["sensor"][0]["geometry"]["coordinates"] == pytest.approx([plan.origin_lon, plan.origin_lat])
    items = kinds["mission_item"]
    nav = plan.mission.nav_items
    assert len(items) == len(nav)
    for f, it in zip(items, nav):
        assert f["geometry"]["coordinates"] == pytest.approx([it.lon_deg, it.lat_deg], abs=1e-7)
        assert f["properties"]["command"] == it.command
        assert f["properties"]["command_name"].startswith("MAV_CMD_NAV_")
    seqs = [f["properties"]["seq"] for f in items]
    assert seqs == list(range(1 if plan.mission.has_home else 0, len(plan.mission)))
    assert ("home" in kinds) == plan.mission.has_home


def test_kml_well_formed(tmp_path, plan):
    path = files.write(plan, tmp_path / "route.kml")
    root = ET.parse(path).getroot()
    assert root.tag == f"{KML}kml"
    doc = root.find(f"{KML}Document")
    marks = doc.findall(f"{KML}Placemark")
    names = [m.findtext(f"{KML}name") for m in marks]
    assert names[:4] == ["route", "target circle", "start", "sensor"]
    line = marks[0].find(f"{KML}LineString/{KML}coordinates").text.split()
    lonlat = np.array([[float(v) for v in c.split(",")] for c in line])
    assert lonlat.shape[1] == 2
    assert lonlat[0] == pytest.approx([plan.start_lon, plan.start_lat], abs=1e-7)
    _, _, d = GEOD.inv(lonlat[:-1, 0], lonlat[:-1, 1], lonlat[1:, 0], lonlat[1:, 1])
    assert np.sum(d) == pytest.approx(plan.path.length, rel=1e-3)
    ring = marks[1].find(f"{KML}Polygon/{KML}outerBoundaryIs/{KML}LinearRing/{KML}coordinates").text.split()
    assert ring[0] == ring[-1] and len(ring) >= 4
    pts = np.array([[float(v) for v in c.split(",")] for c in ring])
    _, _, r = GEOD.inv(np.full(len(pts), plan.origin_lon), np.full(len(pts), plan.origin_lat), pts[:, 0], pts[:, 1])
    assert r == pytest.approx(np.full(len(pts), plan.circle_radius_m), abs=0.02)
    item_marks = marks[4:]
    assert len(item_marks) == len(plan.mission)  # home + items, all with positions
    assert item_marks[-1].findtext(f"{KML}name").endswith("NAV_LOITER_UNLIM")
    c = item_marks[-1].find(f"{KML}Point/{KML}coordinates").text
    assert [float(v) for v in c.split(",")] == pytest.approx([plan.origin_lon, plan.origin_lat], abs=1e-7)


def test_plan_json_round_trip(tmp_path, any_plan):
    path = files.write(any_plan, tmp_path / "plan.json")
    text = path.read_text()
    assert "NaN" not in text
    back = files.read_plan(path)
    assert plan_json.dumps(back) == text
    assert back.path == any_plan.path
    assert np.array_equal(back.waypoints, any_plan.waypoints)
    assert back.mission.autopilot == any_plan.mission.autopilot
    for a, b in zip(back.mission.items, any_plan.mission.items):
        assert all((math.isnan(u) and math.isnan(v)) or u == v for u, v in zip(a.params, b.params))
        assert (a.command, a.frame, a.lat_deg, a.lon_deg, a.alt_m) == (b.command, b.frame, b.lat_deg, b.lon_deg, b.alt_m)
    if not any(it.has_nan() for it in back.mission.items):
        assert files.read_mission(path).items == back.mission.items
    with pytest.raises(InputError, match="px4|ardupilot"):
        files.read_mission(path, autopilot="px4" if any_plan.autopilot == "ardupilot" else "ardupilot")
