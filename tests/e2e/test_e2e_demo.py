"""``loiterpath demo`` end to end on the embedded simulator: exit code, files, summary."""

from __future__ import annotations

import json

import pytest

from loiterpath.cli import main

pytest.importorskip("loiterpath.sim.vehicle")

FILES = ("mission.waypoints", "mission.plan", "mission.geojson", "mission.kml", "plan.json", "track.tlog",
         "flight.tlog", "report.json")


def test_demo_cli_passes_and_leaves_every_file(tmp_path, capsys):
    out = tmp_path / "demo"
    rc = main(["demo", "--out", str(out), "--quiet"])
    text = capsys.readouterr().out
    assert rc == 0, text
    for name in FILES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    pytest.importorskip("matplotlib")
    assert (out / "report.png").stat().st_size > 10_000
    report = json.loads((out / "report.json").read_text())
    assert report["passed"] is True
    plan = json.loads((out / "plan.json").read_text())
    assert plan["format"] == "loiterpath-plan"
    for word in ("path:", "time to capture: planned", "transit cross-track: RMS", "loiter radius:",
                 "direction:", "verdict: PASSED"):
        assert word in text, word
    # the route went from the holding point to the sensor, about 1.5 km
    assert 1000.0 < plan["expected_length_m"] < 2500.0


def test_demo_bad_arguments_exit_2(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path / "x"), "--speedup", "0", "--quiet"]) == 2
    assert main(["demo", "--out", str(tmp_path / "x"), "--arduplane", str(tmp_path / "missing"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "speedup" in err and "does not exist" in err


def test_demo_help_has_an_example(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["demo", "--help"])
    assert ei.value.code == 0
    assert "example" in capsys.readouterr().out
