"""``loiterpath solve`` on the command line."""

from __future__ import annotations

import json
import math

import pytest

from loiterpath.cli import main
from reference import brute_force_to_circle

BASE = ["solve", "--start", "0,-500", "--heading", "90", "--center", "0,0", "--radius", "120", "--turn-radius", "60"]


def test_text_output(capsys):
    assert main(BASE + ["--direction", "cw"]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    word, length = first.split()[0], float(first.split()[1])
    assert "arriving cw" in first
    # heading 90 compass = east = 0 rad
    assert length == pytest.approx(brute_force_to_circle((0.0, -500.0, 0.0), (0.0, 0.0), 120.0, 60.0, "cw"), abs=1e-3)
    assert len([ln for ln in out.splitlines() if ln.strip()[:2].rstrip(".").isdigit()]) == len(word)
    assert out.splitlines()[-1].startswith("end: x ")


def test_json_output_is_consistent(capsys):
    assert main(BASE + ["--json", "--direction", "either"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["method"] == "analytic"
    assert doc["direction"] in ("cw", "ccw")
    assert "".join(s["kind"] for s in doc["segments"]) == doc["word"]
    assert sum(s["length"] for s in doc["segments"]) == pytest.approx(doc["length"], rel=1e-12)
    end = doc["end"]
    assert math.hypot(end["x"], end["y"]) == pytest.approx(120.0, rel=1e-9)
    # compass heading of the tangent: ccw circulation heads 90 deg left of the outward radial
    radial = math.degrees(math.atan2(end["x"], end["y"]))  # compass bearing from the centre
    expected = (radial + (-90.0 if doc["direction"] == "ccw" else 90.0)) % 360.0
    assert abs((end["heading_deg"] - expected + 180.0) % 360.0 - 180.0) < 1e-6


def test_dbm_method(capsys):
    assert main(BASE + ["--method", "dbm", "--levels", "36", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["method"] == "dbm(36)"
    assert main(BASE + ["--json"]) == 0
    exact = json.loads(capsys.readouterr().out)
    assert doc["length"] >= exact["length"] * (1 - 1e-12)


def test_negative_coordinates(capsys):
    assert main(["solve", "--start", "-300,-40.5", "--heading", "-45", "--center", "-10,-20", "--radius", "50",
                 "--turn-radius", "25"]) == 0
    assert "end:" in capsys.readouterr().out


@pytest.mark.parametrize(
    "change,needle",
    [
        (["--radius", "0"], "--radius"),
        (["--turn-radius", "nan"], "--turn-radius"),
        (["--start", "1,2,3"], "--start"),
        (["--center", "a,b"], "--center"),
        (["--heading", "inf"], "--heading"),
        (["--method", "dbm", "--levels", "0"], "--levels"),
        (["--levels", "10"], "--levels"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, change, needle):
    args = list(BASE)
    for i in range(0, len(change), 2):
        if change[i] in args:
            args[args.index(change[i]) + 1] = change[i + 1]
        else:
            args += change[i:i + 2]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert len(err.strip().splitlines()) == 1


def test_help_has_an_example(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["solve", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "example:" in out and "loiterpath solve --start" in out
