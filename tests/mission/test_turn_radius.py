"""Turn radius from airspeed, bank limit, wind and the L1 tuning."""

from __future__ import annotations

import math

import pytest

from loiterpath.errors import InputError
from loiterpath.mission.turn_radius import (
    GRAVITY_MSS, bank_turn_radius_m, l1_distance_m, l1_trackable_radius_m, plan_turn_radius,
    wind_from, worst_case_groundspeed_ms,
)


def test_bank_radius_formula():
    # 20 m/s at 45 deg: V^2 / g
    assert bank_turn_radius_m(20.0, 45.0) == pytest.approx(400.0 / GRAVITY_MSS)
    assert bank_turn_radius_m(22.0, 65.0) == pytest.approx(22.0 ** 2 / (GRAVITY_MSS * math.tan(math.radians(65))))


def test_l1_distance_matches_reference_figure():
    # reference: "L1 distance is about 79 m here" at 22 m/s, period 15, damping 0.75
    assert l1_distance_m(22.0, 15.0, 0.75) == pytest.approx(78.8, abs=0.1)
    # L1 / (4 zeta^2) * (1 + Kx K / V^2), plus 5 %
    assert l1_trackable_radius_m(22.0, margin=0.0) == pytest.approx(78.8 / 2.25 * (1 + 184.2 / 484), rel=1e-3)
    assert l1_trackable_radius_m(22.0) == pytest.approx(1.05 * l1_trackable_radius_m(22.0, margin=0.0))


def test_trackable_radius_separates_the_measured_cases():
    # 49 m arcs tracked well (they sat on the limit), 30 m arcs did not, at 22-23.5 m/s, period 15
    for gs in (22.0, 23.5):
        r = l1_trackable_radius_m(gs, 15.0, 0.75, margin=0.0)
        assert 45.0 < r < 51.0 and r > 1.5 * 30.0
    # a shorter period tracks tighter
    assert l1_trackable_radius_m(22.0, 10.0) < l1_trackable_radius_m(22.0, 15.0)


def test_sitl_plane_is_l1_limited():
    tr = plan_turn_radius(22.0, 65.0)
    assert tr.limited_by == "l1"
    assert tr.radius_m == pytest.approx(tr.l1_radius_m)
    assert tr.bank_radius_m == pytest.approx(23.0, abs=0.1)


def test_low_bank_is_bank_limited_with_margin():
    tr = plan_turn_radius(22.0, 20.0, margin=0.2)
    assert tr.limited_by == "bank"
    assert tr.radius_m == pytest.approx(1.2 * 22.0 ** 2 / (GRAVITY_MSS * math.tan(math.radians(20))))


def test_wind_uses_worst_case_groundspeed():
    calm = plan_turn_radius(22.0, 30.0, (0.0, 0.0))
    windy = plan_turn_radius(22.0, 30.0, (3.0, 4.0))
    assert windy.groundspeed_max_ms == pytest.approx(27.0)
    assert windy.radius_m == pytest.approx(calm.radius_m * (27.0 / 22.0) ** 2)
    assert worst_case_groundspeed_ms(20.0, (0.0, -5.0)) == pytest.approx(25.0)


def test_wind_from_is_the_direction_it_blows_from():
    we, wn = wind_from(270.0, 10.0)  # from the west: blows east
    assert we == pytest.approx(10.0) and wn == pytest.approx(0.0, abs=1e-9)
    we, wn = wind_from(0.0, 5.0)  # from the north: blows south
    assert wn == pytest.approx(-5.0) and we == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("args,match", [
    ((22.0, 0.0), "bank_limit_deg"), ((22.0, 90.0), "bank_limit_deg"), ((-1.0, 30.0), "airspeed_ms"),
    ((float("nan"), 30.0), "airspeed_ms"),
])
def test_bad_inputs(args, match):
    with pytest.raises(InputError, match=match):
        plan_turn_radius(*args)


def test_wind_faster_than_airspeed_is_refused():
    with pytest.raises(InputError, match="wind"):
        plan_turn_radius(10.0, 30.0, (12.0, 0.0))


def test_the_roll_reserve_binds_only_in_strong_wind():
    """Reproduction (ArduPlane SITL, 8 m/s, roll limit 65 deg): a first arc planned at the L1
    minimum (61.9 m) was flown at the roll limit for 3 s and left 34 m wide. With the autopilot's
    roll limit given, the radius keeps 30 % of its acceleration in reserve."""
    from loiterpath.mission.turn_radius import LOITER_OFFSET_ACCEL, ROLL_RESERVE, wind_from

    calm = plan_turn_radius(23.5, 65.0, roll_limit_deg=65.0)
    assert calm.limited_by == "l1" and calm.radius_m == plan_turn_radius(23.5, 65.0).radius_m
    windy = plan_turn_radius(23.5, 65.0, wind_from(0.0, 8.0), roll_limit_deg=65.0)
    gs = 31.5
    assert windy.limited_by == "roll"
    assert windy.radius_m == pytest.approx((1 + ROLL_RESERVE) * (gs * gs + LOITER_OFFSET_ACCEL)
                                           / (9.80665 * math.tan(math.radians(65.0))))
    assert 72.0 < windy.radius_m < 74.0 and windy.radius_m > plan_turn_radius(23.5, 65.0, wind_from(0.0, 8.0)).radius_m
    # a planning bank limit alone (no autopilot roll limit) is unchanged
    assert plan_turn_radius(22.0, 45.0).radius_m == pytest.approx(59.225, abs=0.01)
