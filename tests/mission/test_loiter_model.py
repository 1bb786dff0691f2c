"""The loiter model (flown vs commanded radius) against the SITL figures, and its file form."""

from __future__ import annotations

import json

import numpy as np
import pytest

from loiterpath.errors import InputError
from loiterpath.mission.loiter_model import LoiterModel, eas2tas

ALT_AMSL = 684.0  # SITL home 584 m + 100 m


def test_eas2tas_isa():
    assert eas2tas(0.0) == pytest.approx(1.0)
    # reference: "x1.063 here" for EAS2TAS^2 at 684 m; ISA gives 1.068
    assert eas2tas(ALT_AMSL) ** 2 == pytest.approx(1.065, abs=0.005)
    assert eas2tas(11000.0) == pytest.approx(1.0 / np.sqrt(0.2971), rel=2e-3)  # ISA tropopause
    assert np.all(np.diff(eas2tas(np.array([0.0, 1000.0, 2000.0]))) > 0)


@pytest.mark.parametrize("commanded,flown,tol", [(80, 96.5, 0.5), (100, 116.0, 0.5), (120, 136.0, 0.5),
                                                 (150, 166.0, 1.0)])  # "about 166"
def test_default_model_reproduces_sitl_radii(commanded, flown, tol):
    m = LoiterModel.for_l1_period(15.0)
    assert m.flown_radius(commanded, ALT_AMSL) == pytest.approx(flown, abs=tol)


def test_sea_level_and_shorter_period():
    assert LoiterModel.for_l1_period(15.0).flown_radius(80, 0.0) == pytest.approx(91.5, abs=0.5)
    assert LoiterModel.for_l1_period(10.0).flown_radius(80, ALT_AMSL) == pytest.approx(90.4, abs=0.5)
    # the offset shrinks with a shorter period (as period^2) and with a larger radius (as 1/R)
    assert LoiterModel.for_l1_period(10.0).offset_area_m2 == pytest.approx(
        LoiterModel.for_l1_period(15.0).offset_area_m2 * (10 / 15) ** 2)
    m = LoiterModel.for_l1_period(15.0)
    off = [m.flown_radius(c, ALT_AMSL) - m.nav_radius(c, ALT_AMSL) for c in (40, 80, 160)]
    assert off[0] > off[1] > off[2] > 0


def test_small_loiters_match_the_embedded_simulator_trend():
    # the simulator settles 30/35/40 m commanded at 52.8/56.8/60.8 m (offset * R ~ 1100 m^2)
    m = LoiterModel.for_l1_period(15.0)
    for c, sim in ((30, 52.8), (35, 56.8), (40, 60.8)):
        assert m.flown_radius(c, ALT_AMSL) == pytest.approx(sim, abs=1.0)


def test_linear_model_is_still_supported():
    m = LoiterModel(gain=0.927, offset_m=17.2)
    assert m.flown_radius(80, ALT_AMSL) == pytest.approx(0.927 * eas2tas(ALT_AMSL) ** 2 * 80 + 17.2)
    assert m.offset_area_m2 == 0.0
    with pytest.raises(InputError, match="offset_area_m2"):
        LoiterModel(offset_area_m2=-1.0)


def test_plain_model_is_constant_offset():
    m = LoiterModel()
    assert m.gain == 1.0 and 10.0 <= m.offset_m <= 12.0 and m.use_eas2tas
    assert m.flown_radius(80, 0.0) == pytest.approx(80 + m.offset_m)
    no_scale = LoiterModel(gain=1.0, offset_m=0.0, use_eas2tas=False)
    assert no_scale.flown_radius(80, 3000.0) == pytest.approx(80.0)


def test_commanded_for_inverts_flown_radius():
    m = LoiterModel.for_l1_period(15.0)
    for flown in (50.0, 96.5, 300.0, 2000.0):
        c = m.commanded_for(flown, ALT_AMSL)
        assert m.flown_radius(c, ALT_AMSL) == pytest.approx(flown)
    arr = m.flown_radius(np.array([80.0, 100.0]), ALT_AMSL)
    assert arr.shape == (2,)


def test_nav_radius_is_scaled_commanded():
    m = LoiterModel.for_l1_period(15.0)
    assert m.nav_radius(80.0, ALT_AMSL) == pytest.approx(80.0 * eas2tas(ALT_AMSL) ** 2)
    assert m.nav_radius(80.0, ALT_AMSL) < m.flown_radius(80.0, ALT_AMSL)


def test_save_load_round_trip(tmp_path):
    m = LoiterModel(gain=0.95, offset_m=12.5, use_eas2tas=False, offset_area_m2=300.0)
    p = m.save(tmp_path / "model.json")
    assert LoiterModel.load(p) == m
    assert json.loads(p.read_text())["format"] == "loiterpath-loiter-model"
    assert LoiterModel.from_dict(m.to_dict()) == m


@pytest.mark.parametrize("content,match", [
    ("not json", "not valid JSON"), ('{"gain": 1}', "missing offset_m"), ("[1, 2]", "JSON object"),
    ('{"gain": -1, "offset_m": 0}', "gain"), ('{"gain": 1, "offset_m": "x"}', "offset_m"),
    ('{"format": "other", "gain": 1, "offset_m": 0}', "not a loiter model"),
])
def test_load_rejects_bad_files(tmp_path, content, match):
    p = tmp_path / "bad.json"
    p.write_text(content)
    with pytest.raises(InputError, match=match):
        LoiterModel.load(p)


def test_load_missing_file_names_it(tmp_path):
    with pytest.raises(InputError, match="nope.json"):
        LoiterModel.load(tmp_path / "nope.json")


def test_frozen():
    m = LoiterModel()
    with pytest.raises(Exception):
        m.gain = 2.0  # type: ignore[misc]
