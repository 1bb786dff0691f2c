"""Round trips of the mission formats: Mission -> file -> Mission, within each format's tolerance."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath import files
from loiterpath.errors import InputError
from loiterpath.files import qgc_plan, wpl
from loiterpath.mission.items import Mission, MissionItem


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def assert_items_equal(got: MissionItem, want: MissionItem, close=same, check_current=True) -> None:
    assert (got.command, got.frame, got.autocontinue) == (want.command, want.frame, want.autocontinue)
    if check_current:
        assert got.current == want.current
    for name in ("param1", "param2", "param3", "param4", "lat_deg", "lon_deg", "alt_m"):
        assert close(getattr(want, name), getattr(got, name)), (name, getattr(want, name), getattr(got, name))


# ---------------------------------------------------------------- QGC WPL 110 (.waypoints)

def test_waypoints_round_trip_ardupilot(tmp_path, plan):
    path = files.write(plan, tmp_path / "m.waypoints")
    text = path.read_text()
    assert text.splitlines()[0] == "QGC WPL 110"
    lines = text.splitlines()[1:]
    assert len(lines) == len(plan.mission)
    assert all(len(line.split("\t")) == 12 for line in lines)
    back = files.read_mission(path)
    assert back.autopilot == "ardupilot" and len(back) == len(plan.mission)
    for got, want in zip(back.items, plan.mission.items):
        assert_items_equal(got, want, close=wpl.within_tolerance)
    # line 0 is the home item itself
    assert lines[0].split("\t")[3] == "16"
    assert float(lines[0].split("\t")[8]) == pytest.approx(plan.mission.items[0].lat_deg, abs=wpl.TOLERANCE)


def test_waypoints_px4_has_home_line_which_reading_drops(tmp_path, make_plan):
    plan = make_plan(autopilot="px4", nan_param4=True)
    path = files.write(plan, tmp_path / "m.waypoints")
    lines = path.read_text().splitlines()[1:]
    assert len(lines) == len(plan.mission) + 1
    home = lines[0].split("\t")
    assert [float(v) for v in home[8:11]] == pytest.approx(list(plan.home), abs=wpl.TOLERANCE)
    back = files.read_mission(path, autopilot="px4")
    assert back.autopilot == "px4" and len(back) == len(plan.mission)
    for got, want in zip(back.items, plan.mission.items):
        assert_items_equal(got, want, close=wpl.within_tolerance)
    # read as ArduPilot, line 0 stays as its home item
    assert len(files.read_mission(path)) == len(plan.mission) + 1


def test_waypoints_precision_is_six_decimals(tmp_path):
    """The tolerance claim, measured: MAVWPLoader writes %f, so the 7th decimal is lost."""
    item = MissionItem(16, 6, 0.1234567, 0.0, -79.9999996, 0.0, 47.12345678, 8.98765432, 100.0000004)
    m = Mission((MissionItem(16, 0), item))
    path = files.write(m, tmp_path / "p.waypoints")
    got = files.read_mission(path).items[1]
    assert got.lat_deg == 47.123457 and got.lon_deg == 8.987654 and got.param1 == 0.123457
    assert abs(got.lat_deg - item.lat_deg) <= wpl.TOLERANCE
    assert got.lat_e7 != item.lat_e7 and abs(got.lat_e7 - item.lat_e7) <= 5


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
param = st.one_of(finite, st.just(math.nan))
items_strategy = st.builds(
    MissionItem,
    command=st.integers(0, 65535), frame=st.integers(0, 255),
    param1=param, param2=param, param3=param, param4=param,
    lat_deg=st.floats(-90, 90), lon_deg=st.floats(-180, 180),
    alt_m=st.floats(-1000, 1e5, allow_nan=False),
    autocontinue=st.booleans(), current=st.booleans(),
)


@settings(max_examples=60, deadline=None)
@given(items=st.lists(items_strategy, min_size=0, max_size=8), px4=st.booleans())
def test_waypoints_round_trip_any_items(items, px4):
    autopilot = "px4" if px4 else "ardupilot"
    mission = Mission(tuple(items), autopilot=autopilot)
    with tempfile.TemporaryDirectory() as d:
        path = files.write(mission, Path(d) / "h.waypoints")
        back = files.read_mission(path, autopilot=autopilot)
    assert len(back) == len(mission)
    for got, want in zip(back.items, mission.items):
        if want.command == 0 and got.command == 16:
            # MAVWPLoader turns a command-0 line 0 (Mission Planner's home) into NAV_WAYPOINT
            assert not px4 and got is back.items[0]
            want = MissionItem(**{**want.__dict__, "command": 16})
        assert_items_equal(got, want, close=wpl.within_tolerance)


# ---------------------------------------------------------------- QGroundControl (.plan)

def test_qgc_plan_structure(tmp_path, plan):
    path = files.write(plan, tmp_path / "m.plan")
    doc = json.loads(path.read_text())
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"]["version"] == 2
    m = doc["mission"]
    assert (m["version"], m["firmwareType"], m["vehicleType"], m["globalPlanAltitudeMode"]) == (2, 3, 1, 1)
    assert m["cruiseSpeed"] == plan.airspeed_ms and m["hoverSpeed"] > 0
    home = plan.mission.items[0]
    assert m["plannedHomePosition"] == [home.lat_deg, home.lon_deg, home.alt_m]
    assert len(m["items"]) == len(plan.mission) - 1  # home is not an item
    for i, (it, want) in enumerate(zip(m["items"], plan.mission.nav_items)):
        assert it["type"] == "SimpleItem" and it["doJumpId"] == i + 1
        assert it["frame"] == 3 and it["AltitudeMode"] == 1  # relative-alt, as QGC saves it
        assert it["params"][4:] == [want.lat_deg, want.lon_deg, want.alt_m]
        assert it["Altitude"] == want.alt_m and it["autoContinue"] is True
        assert len(it["params"]) == 7


def test_qgc_plan_round_trip(tmp_path, any_plan):
    path = files.write(any_plan, tmp_path / "m.plan")
    assert "NaN" not in path.read_text()
    back = files.read_mission(path)
    want = any_plan.mission
    assert back.autopilot == want.autopilot and len(back) == len(want)
    if want.has_home:
        assert back.items[0] == want.items[0]  # the planner-style home placeholder comes back whole
    for got, w in zip(back.nav_items, want.nav_items):
        assert_items_equal(got, w, check_current=False)
    doc = json.loads(path.read_text())
    if want.autopilot == "px4":
        assert doc["mission"]["firmwareType"] == 12
        assert doc["mission"]["plannedHomePosition"] == list(any_plan.home)
        assert doc["mission"]["items"][0]["params"][3] is None  # NaN as null


@settings(max_examples=60, deadline=None)
@given(items=st.lists(items_strategy.filter(lambda it: it.frame not in (0, 3, 10)), max_size=8),
       px4=st.booleans())
def test_qgc_plan_round_trip_any_items(items, px4):
    """Exact: JSON keeps float64. Not kept: ``current``, and the home item beyond its position."""
    autopilot = "px4" if px4 else "ardupilot"
    mission = Mission(tuple(items), autopilot=autopilot)
    text = qgc_plan.dumps(mission)
    back = qgc_plan.from_dict(json.loads(text), "hypothesis.plan")
    assert back.autopilot == autopilot
    if not px4 and not items:
        assert len(back) == 1  # a home item at plannedHomePosition [0, 0, 0]
        return
    assert len(back) == len(mission)
    for got, want in zip(back.nav_items, mission.nav_items):
        assert_items_equal(got, want, check_current=False)


def test_qgc_plan_frames_mapping(tmp_path):
    items = (MissionItem(16, 0), MissionItem(16, 3, lat_deg=1, lon_deg=2, alt_m=3),
             MissionItem(16, 0, lat_deg=1, lon_deg=2, alt_m=300), MissionItem(16, 10, lat_deg=1, lon_deg=2))
    path = files.write(Mission(items), tmp_path / "f.plan")
    doc = json.loads(path.read_text())
    assert [it["frame"] for it in doc["mission"]["items"]] == [3, 0, 10]
    assert [it["AltitudeMode"] for it in doc["mission"]["items"]] == [1, 2, 4]
    back = files.read_mission(path)
    assert [it.frame for it in back.items] == [0, 6, 5, 11]  # item 0: the home placeholder


def test_qgc_plan_refuses_complex_item(tmp_path, plan):
    path = files.write(plan, tmp_path / "c.plan")
    doc = json.loads(path.read_text())
    doc["mission"]["items"].insert(2, {"type": "ComplexItem", "complexItemType": "survey", "version": 5})
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"c\.plan.*items\[2\].*survey"):
        files.read_mission(path)


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(fileType="Mission"), "fileType"),
    (lambda d: d["mission"].update(version=1), "mission version"),
    (lambda d: d["mission"]["items"][0].update(params=[0, 0]), "7 numbers"),
    (lambda d: d["mission"]["items"][0]["params"].__setitem__(4, "x"), r"params\[4\]"),
    (lambda d: d["mission"]["items"][0].pop("command"), "command"),
    (lambda d: d["mission"].update(plannedHomePosition=[1, 2]), "plannedHomePosition"),
])
def test_qgc_plan_malformed(tmp_path, plan, mutate, message):
    path = files.write(plan, tmp_path / "bad.plan")
    doc = json.loads(path.read_text())
    mutate(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=message) as exc:
        files.read_mission(path)
    assert "bad.plan" in str(exc.value)


# ---------------------------------------------------------------- malformed files name themselves

@pytest.mark.parametrize("name, content", [
    ("bad.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\n"),
    ("bad.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tabc\t8\t400\t1\n"),
    ("bad.waypoints", "not a waypoint file\n"),
    ("bad.waypoints", b"\xff\xfe\x00binary"),
    ("bad.plan", "{not json"),
    ("bad.plan", b"\xff\xfe\x00binary"),
    ("bad.json", "[1, 2, 3]"),
    ("bad.json", "{\"format\": \"loiterpath-plan\", \"version\": 1}"),
    ("bad.json", "{\"format\": \"loiterpath-plan\", \"version\": 99}"),
])
def test_malformed_file_input_error_names_it(tmp_path, name, content):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    with pytest.raises(InputError) as exc:
        files.read_mission(path)
    assert name in str(exc.value)


def test_missing_file_input_error(tmp_path):
    for name in ("none.waypoints", "none.plan", "none.json"):
        with pytest.raises(InputError, match=name):
            files.read_mission(tmp_path / name)
    with pytest.raises(InputError, match="none.json"):
        files.read_plan(tmp_path / "none.json")


def test_read_mission_from_route_formats_refused(tmp_path, plan):
    for suffix in (".geojson", ".kml"):
        path = files.write(plan, tmp_path / f"r{suffix}")
        with pytest.raises(InputError, match="no mission"):
            files.read_mission(path)


# ---------------------------------------------------------------- with the real planner

@pytest.mark.parametrize("autopilot, encoding", [("ardupilot", "arcs"), ("ardupilot", "waypoints"),
                                                 ("px4", "waypoints")])
def test_planner_missions_round_trip_every_format(tmp_path, autopilot, encoding):
    from loiterpath.mission import make_plan

    plan = make_plan(start_lat=47.39, start_lon=8.53, start_alt_m=80.0, heading_deg=30.0,
                     sensor_lat=47.3977, sensor_lon=8.5456, radius_m=120.0, loiter_alt_m=100.0,
                     turn_radius_m=90.0, autopilot=autopilot, encoding=encoding, turns=2,
                     home=(47.38, 8.52, 488.0))
    for suffix in files.SUFFIXES:
        files.write(plan, tmp_path / f"out{suffix}")
    want = plan.mission
    back = files.read_mission(tmp_path / "out.waypoints", autopilot=autopilot)
    assert len(back) == len(want)
    for got, w in zip(back.items, want.items):
        assert_items_equal(got, w, close=wpl.within_tolerance)
    back = files.read_mission(tmp_path / "out.plan")
    assert back.autopilot == autopilot and len(back) == len(want)
    for got, w in zip(back.items, want.items):
        assert_items_equal(got, w, check_current=False)
    assert files.read_mission(tmp_path / "out.json").to_dict() == want.to_dict()


def test_waypoints_read_survives_a_mavlink20_variable_set_after_import(tmp_path, monkeypatch):
    """pymavlink's mavwp reads MAVLINK20 from the environment but builds messages from the dialect
    loaded at import; a variable set later (as some pymavlink users do) must not break reading."""
    from pymavlink import mavutil

    from loiterpath.mission.items import Mission, MissionItem

    mission = Mission((MissionItem(16, frame=0), MissionItem(16, lat_deg=-35.0, lon_deg=149.0, alt_m=100.0)))
    target = tmp_path / "m.waypoints"
    files.write(mission, target)
    v2 = getattr(mavutil.mavlink, "WIRE_PROTOCOL_VERSION", "1.0") == "2.0"
    if v2:
        monkeypatch.delenv("MAVLINK20", raising=False)
    else:
        monkeypatch.setenv("MAVLINK20", "1")
    back = files.read_mission(target)
    assert len(back) == 2 and back.items[1].lat_deg == -35.0
