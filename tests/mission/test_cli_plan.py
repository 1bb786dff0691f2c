"""``loiterpath plan``: outputs, printed summary, exit codes, no partial files."""

from __future__ import annotations

import json

import pytest

from loiterpath.cli import main
from loiterpath.mission import Plan
from loiterpath.mission.loiter_model import LoiterModel

BASE = ["plan", "--from", "-35.3550,149.1500,100", "--heading", "90", "--airspeed", "22",
        "--bank-limit", "65", "--sensor", "-35.363262,149.175237", "--radius", "120", "--alt", "120",
        "--home", "-35.363262,149.165237,584"]


def run(argv) -> int:
    """Exit code of ``loiterpath`` for ``argv`` (argparse errors exit through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def test_writes_every_format_and_prints_summary(tmp_path, capsys):
    outs = [tmp_path / n for n in ("m.waypoints", "m.plan", "r.geojson", "r.kml", "p.json")]
    argv = BASE + sum((["-o", str(p)] for p in outs), [])
    assert main(argv) == 0
    for p in outs:
        assert p.is_file() and p.stat().st_size > 0
    out = capsys.readouterr().out
    plan = Plan.from_json((tmp_path / "p.json").read_text())
    assert f"path {plan.path.word}" in out
    assert f"{plan.expected_length_m:.0f} m" in out and f"{plan.expected_time_s:.0f} s" in out
    assert f"{len(plan.mission)} items" in out
    assert f"loiter {plan.direction}" in out
    assert (tmp_path / "m.waypoints").read_text().startswith("QGC WPL 110")
    assert json.loads((tmp_path / "m.plan").read_text())["fileType"] == "Plan"


def test_options_reach_the_plan(tmp_path):
    model = LoiterModel(gain=1.0, offset_m=5.0)
    model.save(tmp_path / "model.json")
    out = tmp_path / "p.json"
    argv = BASE + ["--direction", "cw", "--turns", "3", "--after", "rtl", "--encoding", "waypoints",
                   "--wind-from", "270", "--wind-speed", "5", "--loiter-model", str(tmp_path / "model.json"),
                   "-o", str(out)]
    assert main(argv) == 0
    plan = Plan.from_json(out.read_text())
    assert plan.direction == "cw" and plan.turns == 3 and plan.after == "rtl"
    assert plan.encoding == "waypoints"
    assert plan.wind_ms[0] == pytest.approx(5.0) and abs(plan.wind_ms[1]) < 1e-9
    assert plan.extra["loiter_model"]["offset_m"] == 5.0


def test_px4_turn_radius(tmp_path):
    out = tmp_path / "m.plan"
    argv = ["plan", "--from=-35.3550,149.1500,100", "--heading", "0", "--turn-radius", "60",
            "--sensor", "-35.363262,149.175237", "--radius", "150", "--alt", "80", "--autopilot", "px4",
            "-o", str(out)]
    assert main(argv) == 0
    assert json.loads(out.read_text())["mission"]["firmwareType"] == 12


@pytest.mark.parametrize("change,needle", [
    (["--sensor", "-95,149.17"], "--sensor"),
    (["--radius", "0"], "--radius"),
    (["--radius", "20"], "--radius"),
    (["--radius", "9000"], "--radius"),
    (["--turns", "1.5"], "--turns"),
    (["--bank-limit", "95"], "--bank-limit"),
    (["--wind-speed", "4"], "--wind-from"),
    (["--turn-radius", "50"], "not both"),
    (["--heading", "east"], "--heading"),
    (["--from", "1,2"], "--from"),
    (["--loiter-model", "/nonexistent/model.json"], "model.json"),
])
def test_bad_input_exits_2_one_line_no_file(tmp_path, capsys, change, needle):
    out = tmp_path / "m.waypoints"
    assert run(BASE + change + ["-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [] or all(p.name == "model.json" for p in tmp_path.iterdir())


@pytest.mark.parametrize("bad", ["route.txt", "noext", "/nonexistent/dir/m.plan"])
def test_bad_output_path_writes_nothing(tmp_path, capsys, bad):
    good = tmp_path / "m.waypoints"
    target = bad if bad.startswith("/") else str(tmp_path / bad)
    assert main(BASE + ["-o", str(good), "-o", target]) == 2
    assert not good.exists()
    assert list(tmp_path.iterdir()) == []
    assert "Traceback" not in capsys.readouterr().err


def test_output_is_a_folder(tmp_path):
    (tmp_path / "d.json").mkdir()
    assert main(BASE + ["-o", str(tmp_path / "d.json")]) == 2


def test_missing_required_and_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["plan", "--heading", "90"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["plan", "--help"])
    assert e.value.code == 0
    assert "example:" in capsys.readouterr().out


def test_turning_keeps_the_aircrafts_bank(tmp_path):
    # a start just inside a 250 m ccw circle, heading east: the free path turns left at once
    from loiterpath.mission.planner import local_frame

    lat, lon = local_frame(-35.363262, 149.175237).to_geodetic(40.0, 80.0)
    argv = ["plan", "--from", f"{float(lat):.7f},{float(lon):.7f},100", "--heading", "90", "--turn-radius", "53",
            "--sensor", "-35.363262,149.175237", "--radius", "250", "--alt", "100", "--direction", "ccw"]
    assert main(argv + ["-o", str(tmp_path / "free.json")]) == 0
    assert main(argv + ["--turning", "cw", "-o", str(tmp_path / "kept.json")]) == 0
    free = Plan.from_json((tmp_path / "free.json").read_text())
    kept = Plan.from_json((tmp_path / "kept.json").read_text())
    assert free.path.word[0] == "L" and kept.path.word[0] in "RS"
    assert run(argv + ["--turning", "right", "-o", str(tmp_path / "x.json")]) == 2
    assert not (tmp_path / "x.json").exists()
