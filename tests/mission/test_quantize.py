"""ArduPilot's LOITER_TURNS storage quantisation and representable radii."""

from __future__ import annotations

import pytest

from loiterpath.errors import InputError
from loiterpath.mission.quantize import (
    check_loiter_radius, is_representable_loiter_radius, quantize_acceptance_radius,
    quantize_loiter_radius, quantize_loiter_turns, representable_loiter_radius,
)


@pytest.mark.parametrize("sent,stored", [
    (80.0, 80.0), (80.9, 80.0), (-80.9, 80.0), (255.0, 255.0), (255.5, 250.0), (256.0, 250.0),
    (1234.0, 1230.0), (2550.0, 2550.0), (3000.0, 2550.0), (1.0, 1.0),
])
def test_ardupilot_storage(sent, stored):
    assert quantize_loiter_radius(sent, "ardupilot") == stored


def test_px4_keeps_float32():
    assert quantize_loiter_radius(80.3, "px4") == pytest.approx(80.3, abs=1e-5)


@pytest.mark.parametrize("want,rounding,got", [
    (80.4, "nearest", 80.0), (80.6, "nearest", 81.0), (80.1, "up", 81.0), (80.9, "down", 80.0),
    (254.9, "up", 255.0), (255.2, "up", 260.0), (256.0, "nearest", 255.0), (258.0, "nearest", 260.0),
    (1234.0, "nearest", 1230.0), (1236.0, "nearest", 1240.0), (1231.0, "up", 1240.0), (1.7, "nearest", 2.0),
])
def test_representable(want, rounding, got):
    r = representable_loiter_radius(want, "ardupilot", rounding)
    assert r == got
    assert is_representable_loiter_radius(r, "ardupilot")
    assert quantize_loiter_radius(r, "ardupilot") == r


def test_every_representable_value_survives_storage():
    values = [float(v) for v in range(2, 256)] + [float(v) for v in range(260, 2551, 10)]
    for v in values:
        assert quantize_loiter_radius(v) == v
        assert representable_loiter_radius(v) == v


@pytest.mark.parametrize("bad", [0.5, 2600.0])
def test_unrepresentable_raise(bad):
    with pytest.raises(InputError, match="cannot be commanded"):
        representable_loiter_radius(bad, "ardupilot")


def test_check_loiter_radius():
    assert check_loiter_radius(-120.0) == 120.0
    with pytest.raises(InputError, match="would fly 120"):
        check_loiter_radius(120.5)
    with pytest.raises(InputError):
        check_loiter_radius(1.0)  # means WP_LOITER_RAD


def test_turns_and_acceptance():
    assert quantize_loiter_turns(2.9) == 2.0
    assert quantize_loiter_turns(300) == 255.0
    assert quantize_acceptance_radius(31.7) == 31.0
    assert quantize_acceptance_radius(400) == 255.0
    with pytest.raises(InputError):
        quantize_loiter_turns(-1)
