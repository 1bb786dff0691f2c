"""``loiterpath check`` and ``loiterpath calibrate``: exit codes, outputs, messages."""

from __future__ import annotations

import json
import sys

import pytest
from _check_support import ALT, CENTRE, HOME_AMSL, flown, loiter_track
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from loiterpath.check import save_tlog
from loiterpath.check.synthetic import ideal_track
from loiterpath.cli import main
from loiterpath.mission.loiter_model import LoiterModel



@pytest.fixture
def files(tmp_path, plan_ccw):
    plan = tmp_path / "plan.json"
    plan.write_text(plan_ccw.to_json())
    good = ideal_track(plan_ccw).save_csv(tmp_path / "good.csv")
    bad = ideal_track(plan_ccw, loiter_direction="cw").save_csv(tmp_path / "bad.csv")
    return plan, good, bad


def test_check_pass_writes_report_and_plot(files, tmp_path, capsys):
    plan, good, _ = files
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    assert main(["check", "--plan", str(plan), "--track", str(good), "-o", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "check PASSED" in text and "transit: cross-track" in text
    d = json.loads(out.read_text())
    assert d["passed"] is True
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_check_fail_exit_1(files, capsys):
    plan, _, bad = files
    assert main(["check", "--plan", str(plan), "--track", str(bad), "--quiet"]) == 1
    assert capsys.readouterr().out.strip() == "check FAILED: loiter_reached, direction"


def test_threshold_override_changes_the_verdict(files):
    plan, good, _ = files
    assert main(["check", "--plan", str(plan), "--track", str(good), "-q", "--capture-time", "5"]) == 1
    assert main(["check", "--plan", str(plan), "--track", str(good), "-q", "--transit-rms", "0.5"]) == 0


@pytest.mark.parametrize("which,content,match", [
    ("plan", "{not json", "not valid JSON"),
    ("plan", '{"format": "something"}', "not a loiterpath plan"),
    ("track", "t_s,lat\n1,2\n", "lacks column"),
])
def test_bad_input_exit_2(files, tmp_path, capsys, which, content, match):
    plan, good, _ = files
    p = tmp_path / ("x.json" if which == "plan" else "x.csv")
    p.write_text(content)
    args = ["check", "--plan", str(p if which == "plan" else plan), "--track", str(p if which == "track" else good)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert match in err and str(p) in err


def test_bad_threshold_exit_2(files, capsys):
    plan, good, _ = files
    assert main(["check", "--plan", str(plan), "--track", str(good), "--transit-rms", "-3"]) == 2
    assert "transit_rms_m" in capsys.readouterr().err


def test_missing_plan_file_exit_2(files, tmp_path, capsys):
    _, good, _ = files
    assert main(["check", "--plan", str(tmp_path / "nope.json"), "--track", str(good)]) == 2
    assert "nope.json" in capsys.readouterr().err


def test_plot_without_matplotlib_says_how(files, tmp_path, capsys, monkeypatch):
    plan, good, _ = files
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["check", "--plan", str(plan), "--track", str(good), "--plot", str(tmp_path / "p.png")]) == 2
    assert "pip install 'loiterpath[plot]'" in capsys.readouterr().err


def test_help_has_examples(capsys):
    for cmd in ("check", "calibrate"):
        with pytest.raises(SystemExit) as ei:
            main([cmd, "--help"])
        assert ei.value.code == 0
        assert "examples:" in capsys.readouterr().out


def _calibration_tlog(path, cmds):
    """A .tlog: the loiter items (as uploaded) and the positions of loiters at their flown radii."""
    tr = loiter_track(flown(cmds))
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs, stamps = [], []
    for k, c in enumerate(cmds):
        m = mav.mission_item_int_encode(1, 1, k + 1, 6, 18, 0, 1, 3.0, 0.0, -float(c), 0.0,
                                        int(round(CENTRE[0] * 1e7)), int(round(CENTRE[1] * 1e7)), ALT, 0)
        m.pack(mav)
        msgs.append(m)
        stamps.append(1e9)
    for i in range(len(tr)):
        m = mav.global_position_int_encode(int(tr.t_s[i] * 1000), int(round(tr.lat[i] * 1e7)),
                                           int(round(tr.lon[i] * 1e7)), int((ALT + HOME_AMSL) * 1000),
                                           int(ALT * 1000), 0, 0, 0, 65535)
        m.pack(mav)
        msgs.append(m)
        stamps.append(1e9 + tr.t_s[i])
    return save_tlog(path, msgs, stamps)


def test_calibrate_from_tlog_mission_items(tmp_path, capsys):
    p = _calibration_tlog(tmp_path / "cal.tlog", (80, 100, 120))
    out = tmp_path / "model.json"
    assert main(["calibrate", "--track", str(p), "-o", str(out)]) == 0
    m = LoiterModel.load(out)
    assert m.gain == pytest.approx(0.927, abs=0.01) and m.offset_m == pytest.approx(17.2, abs=1.0)
    assert "commanded 80 m -> flown" in capsys.readouterr().out


def test_calibrate_with_commanded_and_plan(tmp_path, files, capsys):
    plan, _, _ = files
    tr = loiter_track(flown((80, 120))).save_csv(tmp_path / "cal.csv")
    out = tmp_path / "model.json"
    assert main(["calibrate", "--track", str(tr), "--plan", str(plan), "--commanded", "80", "120", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "to fly the planned 100.0 m circle command" in text
    assert LoiterModel.load(out).gain == pytest.approx(0.927, abs=0.01)


def test_calibrate_without_radii_is_bad_input(tmp_path, capsys):
    tr = loiter_track(flown((80,))).save_csv(tmp_path / "c.csv")
    assert main(["calibrate", "--track", str(tr), "-o", str(tmp_path / "m.json")]) == 2
    assert "no commanded radius" in capsys.readouterr().err
