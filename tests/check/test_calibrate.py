"""Calibration recovers a known loiter model from synthetic loiters at two or three radii."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from loiterpath.check import Track
from loiterpath.check.calibrate import LoiterTarget, calibrate, find_loiters
from loiterpath.errors import InputError
from loiterpath.geo import LocalFrame
from loiterpath.mission.loiter_model import LoiterModel

CENTRE = (-35.363262, 149.165237)
HOME_AMSL = 584.0
ALT = 100.0


def loiter_track(flown_radii, turns=3.0, v=23.5, dt=0.2, direction="ccw", noise=0.0, seed=1, transition_s=25.0,
                 lead_in=True, with_amsl=True) -> Track:
    """Circles of the given radii about CENTRE, joined by spirals, after a straight lead-in."""
    k = 1.0 if direction == "ccw" else -1.0
    ts, rs = [0.0], [None]
    t_parts, r_parts = [], []
    t = 0.0
    for i, R in enumerate(flown_radii):
        if i:
            tt = np.arange(0.0, transition_s, dt)
            t_parts.append(t + tt)
            r_parts.append(flown_radii[i - 1] + (R - flown_radii[i - 1]) * tt / transition_s)
            t += transition_s
        dur = turns * 2 * math.pi * R / v
        tt = np.arange(0.0, dur, dt)
        t_parts.append(t + tt)
        r_parts.append(np.full(tt.size, float(R)))
        t += dur
    tc = np.concatenate(t_parts)
    rc = np.concatenate(r_parts)
    phi = np.cumsum(np.concatenate([[0.0], k * v * np.diff(tc) / rc[1:]]))
    x, y = rc * np.cos(phi), rc * np.sin(phi)
    if lead_in:
        tl = np.arange(-60.0, 0.0, dt)
        xl = np.full(tl.size, x[0])
        yl = y[0] + k * v * tl  # flying towards the circle's tangent point
        tc, x, y = np.concatenate([tl, tc]), np.concatenate([xl, x]), np.concatenate([yl, y])
    if noise:
        rng = np.random.default_rng(seed)
        x = x + rng.normal(0, noise, x.size)
        y = y + rng.normal(0, noise, y.size)
    lat, lon = LocalFrame(*CENTRE).to_geodetic(x, y)
    alt = np.full(tc.size, ALT)
    return Track(tc + 100.0, lat, lon, alt, None, np.full(tc.size, v), alt + HOME_AMSL if with_amsl else None,
                 source="synthetic-loiters")


TRUE = LoiterModel(gain=0.927, offset_m=17.2)


def flown(cmds):
    return [TRUE.flown_radius(c, HOME_AMSL + ALT) for c in cmds]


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
