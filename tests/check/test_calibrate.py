"""Calibration recovers a known loiter model from synthetic loiters at two or three radii."""

from __future__ import annotations

import json

import pytest

from _check_support import ALT, CENTRE, HOME_AMSL, TRUE, flown, loiter_track

from loiterpath.check.calibrate import LoiterTarget, calibrate, find_loiters
from loiterpath.errors import InputError
from loiterpath.mission.loiter_model import LoiterModel

def test_find_loiters_sees_each_radius():
    radii = flown([80, 100, 120])
    found = find_loiters(loiter_track(radii), *CENTRE, radius_hint_m=80)
    assert len(found) == 3
    for d, r in zip(found, radii):
        assert d["radius_m"] == pytest.approx(r, abs=0.3)
        assert d["direction"] == "ccw" and d["turns"] > 2.0


@pytest.mark.parametrize("cmds", [(80, 120), (80, 100, 120), (60, 150)])
def test_calibrate_recovers_gain_and_offset(cmds):
    cal = calibrate([loiter_track(flown(cmds))], [LoiterTarget(*CENTRE, cmds, "test")])
    assert cal.model.gain == pytest.approx(TRUE.gain, abs=0.01)
    assert cal.model.offset_m == pytest.approx(TRUE.offset_m, abs=0.8)
    assert max(abs(r) for r in cal.residuals_m) < 0.5
    assert [s.commanded_m for s in cal.samples] == sorted(cmds)
    assert all(s.alt_amsl_m == pytest.approx(HOME_AMSL + ALT) for s in cal.samples)
    assert cal.samples[0].groundspeed_ms == pytest.approx(23.5)


def test_calibrate_with_noise_and_cw():
    cmds = (80, 100, 120)
    tr = loiter_track(flown(cmds), direction="cw", noise=0.7, seed=3, turns=4)
    cal = calibrate([tr], [LoiterTarget(*CENTRE, cmds, "test")])
    assert cal.model.gain == pytest.approx(TRUE.gain, abs=0.02)
    assert cal.model.offset_m == pytest.approx(TRUE.offset_m, abs=1.5)
    assert all(s.direction == "cw" for s in cal.samples)


def test_calibrate_from_several_tracks():
    tracks = [loiter_track(flown([80])), loiter_track(flown([120]))]
    cal = calibrate(tracks, [LoiterTarget(*CENTRE, (80, 120), "test")])
    assert cal.model.gain == pytest.approx(TRUE.gain, abs=0.01)


def test_one_radius_fits_offset_with_prior_gain(plan_ccw):
    cal = calibrate([loiter_track(flown([80]))], [LoiterTarget(*CENTRE, (80,), "test")])
    prior = LoiterModel.for_l1_period()
    assert cal.model.gain == prior.gain
    assert cal.model.flown_radius(80, HOME_AMSL + ALT) == pytest.approx(flown([80])[0], abs=0.3)
    assert "offset" in cal.method


def test_advice_for_a_plan(plan_ccw):
    # the plan commanded 100 m and expected a 100 m circle; the vehicle flew the TRUE model's circle
    cal = calibrate([loiter_track(flown([80, 100, 120]))], [LoiterTarget(*CENTRE, (80, 100, 120), "test")],
                    plan=plan_ccw)
    assert cal.flown_for_plan_m == pytest.approx(flown([100])[0], abs=0.3)
    want = TRUE.commanded_for(plan_ccw.circle_radius_m, HOME_AMSL + ALT)
    assert cal.command_for_plan_m == pytest.approx(want, abs=0.5)
    text = cal.summary_text()
    assert "to fly the planned 100.0 m circle command" in text


def test_no_amsl_uses_home_altitude():
    cal = calibrate([loiter_track(flown([80, 120]), with_amsl=False)], [LoiterTarget(*CENTRE, (80, 120), "t")],
                    home_alt_amsl_m=HOME_AMSL)
    assert cal.model.gain == pytest.approx(TRUE.gain, abs=0.01)
    cal0 = calibrate([loiter_track(flown([80, 120]), with_amsl=False)], [LoiterTarget(*CENTRE, (80, 120), "t")])
    assert any("sea level" in n for n in cal0.notes)


def test_too_few_loiters_is_bad_input():
    with pytest.raises(InputError, match="found 2 steady loiter"):
        calibrate([loiter_track(flown([80, 120]))], [LoiterTarget(*CENTRE, (80, 100, 120), "t")])
    with pytest.raises(InputError, match="no steady loiter"):
        calibrate([loiter_track(flown([80]), turns=0.5, lead_in=False)], [LoiterTarget(*CENTRE, (80,), "t")])


def test_saved_model_loads_in_the_planner(tmp_path):
    cal = calibrate([loiter_track(flown([80, 120]))], [LoiterTarget(*CENTRE, (80, 120), "t")])
    p = cal.save(tmp_path / "m.json")
    m = LoiterModel.load(p)
    assert m.gain == pytest.approx(cal.model.gain) and m.offset_m == pytest.approx(cal.model.offset_m)
    d = json.loads(p.read_text())
    assert len(d["calibration"]["samples"]) == 2
