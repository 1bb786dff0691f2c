"""Tour missions and the CLI: one loiter item per sensor in order with its turns and direction,
left along the tangent at the planned departure; files written and read back; bad CSV rows exit 2."""

from __future__ import annotations

import json
import math

import pytest

from loiterpath.cli import main
from loiterpath.files import read_mission
from loiterpath.mission.items import MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM
from loiterpath.mission.tour_plan import Sensor, TourPlan, make_tour_plan

CSV = ("lat,lon,radius_m,turns,direction,alt_m\n-35.352,149.178,150,2,ccw,100\n-35.360,149.190,150,1,either,120\n"
       "-35.37,149.17,120,1,cw,100\n-35.345,149.16,150,0,either,100\n")
SENSORS = [Sensor(-35.352, 149.178, 150, 2, "ccw", 100), Sensor(-35.360, 149.190, 150, 1, "either", 120),
           Sensor(-35.37, 149.17, 120, 1, "cw", 100), Sensor(-35.345, 149.16, 150, 0, "either", 100)]
HOME = (-35.363262, 149.165237, 584.0)
START = dict(start_lat=-35.3632, start_lon=149.1652, start_alt_m=120.0, heading_deg=250.0)


def _tour(**kw):
    return make_tour_plan(**START, sensors=SENSORS, airspeed_ms=22.0, bank_limit_deg=45.0, home=HOME, **kw)


def test_ardupilot_tour_has_one_loiter_per_sensor_in_order():
    t = _tour()
    loiters = [(it, r) for it, r in zip(t.mission.items, t.roles) if r == "target-loiter"]
    assert len(loiters) == 4 and (t.proven or t.extra["refined_gain_m"] > 0.0)
    for k, (it, _) in enumerate(loiters):
        s = SENSORS[t.order[k]]
        assert it.command == MAV_CMD_NAV_LOITER_TURNS
        assert it.param1 == s.turns
        assert (it.param3 > 0) == (t.directions[k] == "cw")
        if s.direction != "either":
            assert t.directions[k] == s.direction
        assert abs(it.lat_deg - s.lat) < 1e-6 and abs(it.lon_deg - s.lon) < 1e-6
        assert it.param4 == (0.0 if k == 3 else 1.0)  # tangent exit except at the held last one
    assert t.mission.items[-1].command == MAV_CMD_NAV_LOITER_UNLIM
    # every loiter but the last is followed by its exit marker (or a straight's end) on the tangent
    for k in range(3):
        i = [j for j, r in enumerate(t.roles) if r == "target-loiter"][k]
        assert t.roles[i + 1] in ("loiter-exit", "straight-end")
    back = TourPlan.from_dict(json.loads(t.to_json()))
    assert back.order == t.order and back.mission == t.mission


def _loitered(t) -> int:
    """Visits that get a loiter item: all but 0-turn ones left where they are reached."""
    from loiterpath.mission.tour_encode import touch_and_go

    return sum(not touch_and_go({"turns": SENSORS[i].turns, "arrival": a, "departure": d})
               for i, a, d in zip(t.order, t.arrival_rad, t.departure_rad))


def test_px4_tour_uses_loiter_time_and_return():
    t = _tour(autopilot="px4", end="return")
    cmds = [it.command for it in t.mission.items]
    assert _loitered(t) == 3  # the 0-turn sensor is passed on the way, as a point of the path
    assert cmds.count(MAV_CMD_NAV_LOITER_TIME) == _loitered(t)
    assert cmds[-1] == MAV_CMD_NAV_LOITER_UNLIM
    assert len(t.legs) == 5  # the return leg


def test_cli_writes_every_format(tmp_path, capsys):
    csv = tmp_path / "s.csv"
    csv.write_text(CSV)
    outs = [tmp_path / f"tour{s}" for s in (".waypoints", ".plan", ".json", ".geojson", ".kml", ".png")]
    rc = main(["tour", "--from", "-35.3632,149.1652,120", "--heading", "250", "--airspeed", "22",
               "--bank-limit", "45", "--sensors", str(csv), "--home", "-35.363262,149.165237,584"]
              + [a for o in outs for a in ("-o", str(o))])
    assert rc == 0
    assert all(o.stat().st_size > 0 for o in outs)
    wp = read_mission(outs[0])
    plan = read_mission(outs[1])
    assert len(wp.items) == len(plan.items)
    assert "proven optimum" in capsys.readouterr().out


@pytest.mark.parametrize("text, msg", [
    ("lat,lon\n1,2\n", "missing column radius_m"),
    ("lat,lon,radius_m,colour\n1,2,3,red\n", "unknown column colour"),
    ("lat,lon,radius_m\n-35.1,abc,150\n", ":2: lon must be a number"),
    ("lat,lon,radius_m,direction\n-35.1,149,150,up\n", ":2: direction must be"),
    ("lat,lon,radius_m,turns\n-35.1,149,150,1.5\n", ":2: turns must be a whole number"),
    ("lat,lon,radius_m\n-35.1,149\n", ":2: 2 fields"),
])
def test_cli_bad_rows_exit_2_with_one_line(tmp_path, capsys, text, msg):
    csv = tmp_path / "s.csv"
    csv.write_text(text)
    out = tmp_path / "t.plan"
    with pytest.raises(SystemExit) as exc:
        rc = main(["tour", "--from", "-35.3632,149.1652,120", "--heading", "250", "--turn-radius", "60",
                   "--sensors", str(csv), "-o", str(out)])
        raise SystemExit(rc)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and "\n" not in err
    assert not out.exists()
    _ = math


def test_tour_json_is_a_mission_file_for_upload(tmp_path):
    from loiterpath.tour.export import read_tour, write_tour

    t = _tour(end="return")
    write_tour(t, [tmp_path / "t.json", tmp_path / "t.plan"])
    assert read_mission(tmp_path / "t.json") == t.mission  # what `loiterpath upload t.json` sends
    assert read_tour(tmp_path / "t.json").order == t.order
    assert len(read_mission(tmp_path / "t.plan").items) == len(t.mission.items)
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "loiterpath-tour", "version": 1}')
    from loiterpath.errors import InputError
    with pytest.raises(InputError, match="bad.json"):
        read_mission(bad)


def test_cli_help_has_an_example(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["tour", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "example:" in out and "lat,lon,radius_m,turns,direction,alt_m" in out


def test_cli_return_on_px4(tmp_path, capsys):
    csv = tmp_path / "s.csv"
    csv.write_text(CSV)
    out = tmp_path / "t.plan"
    rc = main(["tour", "--from", "-35.3632,149.1652,120", "--heading", "250", "--airspeed", "22",
               "--bank-limit", "45", "--sensors", str(csv), "--autopilot", "px4", "--end", "return",
               "-o", str(out), "-q"])
    assert rc == 0 and capsys.readouterr().out == ""
    m = read_mission(out)
    assert sum(it.command == MAV_CMD_NAV_LOITER_TIME for it in m.items) == _loitered(_tour(autopilot="px4", end="return"))
