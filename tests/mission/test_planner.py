"""make_plan end to end on the real solver, and its input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mission_support import HOME, SENSOR, base_kwargs
from loiterpath.errors import InputError
from loiterpath.mission import Plan, make_plan
from loiterpath.mission.items import MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_LOITER_TURNS
from loiterpath.mission.loiter_model import LoiterModel, eas2tas
from loiterpath.mission.turn_radius import l1_trackable_radius_m
from loiterpath.mission.planner import local_frame
from loiterpath.mission.quantize import is_representable_loiter_radius


def _local(plan, lat, lon):
    x, y = local_frame(plan.origin_lat, plan.origin_lon).to_local(lat, lon)
    return np.asarray(x), np.asarray(y)


def test_end_to_end_ardupilot_arcs():
    plan = make_plan(**base_kwargs())
    assert isinstance(plan, Plan) and plan.encoding == "arcs" and plan.autopilot == "ardupilot"
    # the path ends tangent to the flown circle, circulating in the plan's direction
    x, y, th = plan.path.end
    assert math.hypot(x, y) == pytest.approx(plan.circle_radius_m, abs=1e-6)
    tangent = math.atan2(y, x) + (math.pi / 2 if plan.direction == "ccw" else -math.pi / 2)
    assert math.cos(th - tangent) == pytest.approx(1.0, abs=1e-9)
    # the commanded radius is representable and the flown circle is what the model predicts
    assert is_representable_loiter_radius(plan.commanded_radius_m, "ardupilot")
    model = LoiterModel.from_dict(plan.extra["loiter_model"])
    alt_amsl = HOME[2] + plan.loiter_alt_m
    assert model.flown_radius(plan.commanded_radius_m, alt_amsl) == pytest.approx(plan.circle_radius_m)
    assert abs(plan.circle_radius_m - 120.0) < 1.0
    # SITL plane: L1-limited turn radius (at the true airspeed), raised to a whole-metre arc command
    tas = plan.extra["true_airspeed_ms"]
    assert tas == pytest.approx(22.0 * eas2tas(alt_amsl))
    assert l1_trackable_radius_m(tas) <= plan.turn_radius_m < l1_trackable_radius_m(tas) + 1.5
    assert model.flown_radius(plan.extra["arc_commanded_radius_m"], alt_amsl) == pytest.approx(plan.turn_radius_m)
    # time = length / ground speed (no wind)
    assert plan.expected_length_m == pytest.approx(plan.path.length)
    assert plan.expected_time_s == pytest.approx(plan.path.length / tas)
    assert plan.groundspeed_ms == pytest.approx(tas)
    # the last recorded waypoint is the arrival point
    wx, wy = _local(plan, plan.waypoints[-1, 0], plan.waypoints[-1, 1])
    assert math.hypot(wx - x, wy - y) < 0.01
    # the target loiter: sign = direction, at the sensor
    tgt = [it for it, r in zip(plan.mission.items, plan.extra["item_roles"]) if r == "target-loiter"][0]
    assert tgt.command == MAV_CMD_NAV_LOITER_TURNS and tgt.param3 == plan.loiter_signed_radius_m
    assert (tgt.lat_deg, tgt.lon_deg) == pytest.approx(SENSOR, abs=1e-9)
    assert not any(it.has_nan() for it in plan.mission.items)


def test_true_airspeed_sets_the_times_and_never_shrinks_the_turn():
    nominal = make_plan(**base_kwargs())
    tas0 = nominal.extra["true_airspeed_ms"]
    fast = make_plan(**base_kwargs(true_airspeed_ms=23.5))
    assert fast.extra["true_airspeed_ms"] == 23.5 and fast.extra["true_airspeed_source"] == "given"
    assert nominal.extra["true_airspeed_source"] == "airspeed_ms x EAS2TAS"
    assert fast.expected_time_s == pytest.approx(fast.path.length / 23.5)
    assert fast.turn_radius_m >= nominal.turn_radius_m
    # a lower measured speed sets the times, but the turn is still sized for the nominal one
    slow = make_plan(**base_kwargs(true_airspeed_ms=tas0 - 2.0))
    assert slow.turn_radius_m == pytest.approx(nominal.turn_radius_m)
    assert slow.expected_time_s == pytest.approx(slow.path.length / (tas0 - 2.0))
    with pytest.raises(InputError, match="true_airspeed_ms"):
        make_plan(**base_kwargs(true_airspeed_ms=-1.0))


def test_start_waypoint_is_a_bool_or_none():
    with pytest.raises(InputError, match="start_waypoint"):
        make_plan(**base_kwargs(start_waypoint="yes"))
    auto = make_plan(**base_kwargs(start_waypoint=True))
    first = auto.extra["item_roles"][1]
    assert first in ("path-start", "arc")  # a first loiter needs none


def test_plan_json_round_trip():
    plan = make_plan(**base_kwargs(encoding="waypoints"))
    back = Plan.from_json(plan.to_json())
    assert back.mission == plan.mission
    assert back.path == plan.path
    assert np.allclose(back.waypoints, plan.waypoints)
    assert back.extra["loiter_model"] == plan.extra["loiter_model"]


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_direction_is_honoured(direction):
    plan = make_plan(**base_kwargs(direction=direction))
    assert plan.direction == direction == plan.path.direction
    assert np.sign(plan.loiter_signed_radius_m) == (1 if direction == "cw" else -1)


def test_px4_plan():
    plan = make_plan(**base_kwargs(autopilot="px4", turns=2))
    assert plan.encoding == "waypoints" and not plan.mission.has_home
    tgt = plan.mission.items[-2]
    assert tgt.command == MAV_CMD_NAV_LOITER_TIME
    # time from turns, the flown radius and the ground speed; PX4 model: flown = commanded
    assert plan.circle_radius_m == pytest.approx(120.0, abs=1e-4)
    tas = 22.0 * eas2tas(HOME[2] + 120.0)
    assert tgt.param1 == pytest.approx(2 * 2 * math.pi * plan.circle_radius_m / tas, rel=1e-6)


def test_wind_changes_time_and_radius():
    calm = make_plan(**base_kwargs(bank_limit_deg=30.0, radius_m=300.0))
    windy = make_plan(**base_kwargs(bank_limit_deg=30.0, radius_m=300.0, wind_ms=(0.0, 8.0)))
    assert windy.turn_radius_m > calm.turn_radius_m
    assert windy.expected_time_s != pytest.approx(calm.expected_time_s)
    assert windy.wind_ms == (0.0, 8.0)


def test_turn_radius_given_and_default_airspeed_noted():
    plan = make_plan(**base_kwargs(airspeed_ms=None, bank_limit_deg=None, turn_radius_m=60.0))
    assert plan.turn_radius_m == pytest.approx(60.0, abs=1.0)
    assert any("airspeed not given" in n for n in plan.notes)


def test_too_short_for_the_climb_is_noted():
    plan = make_plan(**base_kwargs(loiter_alt_m=600.0, max_climb_gradient=0.05))
    assert not plan.extra["altitude_reached"]
    assert any("loiter climbs" in n for n in plan.notes)
    assert plan.mission.items[-2].alt_m == 600.0


def test_custom_loiter_model_used():
    model = LoiterModel(gain=1.0, offset_m=0.0, use_eas2tas=False)
    plan = make_plan(**base_kwargs(loiter_model=model))
    assert plan.commanded_radius_m == 120.0 and plan.circle_radius_m == 120.0


def test_frame_is_cached():
    assert local_frame(*SENSOR) is local_frame(*SENSOR)


@pytest.mark.parametrize("over,match", [
    (dict(start_lat=91.0), "start_lat"), (dict(sensor_lon=200.0), "sensor_lon"),
    (dict(radius_m=0.0), "radius_m"), (dict(radius_m=-5.0), "radius_m"),
    (dict(radius_m=30.0), "radius_m"),  # below the turn radius
    (dict(radius_m=5000.0), "radius_m"),  # not representable (max 2550 m commanded)
    (dict(radius_m=8.0), "radius_m"),  # tighter than any commanded loiter flies
    (dict(turns=1.5), "turns"), (dict(turns=-1), "turns"),
    (dict(direction="left"), "direction"), (dict(after="land"), "after"),
    (dict(autopilot="inav"), "autopilot"), (dict(encoding="splines"), "encoding"),
    (dict(autopilot="px4", encoding="arcs"), "encoding"),
    (dict(turn_radius_m=50.0), "not both"), (dict(bank_limit_deg=None), "bank_limit_deg"),
    (dict(bank_limit_deg=95.0), "bank_limit_deg"), (dict(airspeed_ms=-3.0), "airspeed_ms"),
    (dict(wind_ms=(30.0, 0.0)), "wind"), (dict(wind_ms=(1.0,)), "wind_ms"),
    (dict(home=(1.0, 2.0)), "home"), (dict(heading_deg=float("nan")), "heading_deg"),
    (dict(loiter_alt_m="high"), "loiter_alt_m"), (dict(loiter_model="model.json"), "loiter_model"),
    (dict(start_lat=10.0), "km from the sensor"),
    (dict(turn_radius_m=38.0, bank_limit_deg=None), "turn_radius_m.*3 commanded radii"),
    (dict(turn_radius_m=25.0, bank_limit_deg=None), "turn_radius_m.*tighter than any commanded loiter"),
    (dict(radius_m=38.0, turn_radius_m=30.0, bank_limit_deg=None, encoding="waypoints"), "radius_m.*3 commanded"),
])
def test_bad_input_names_the_argument(over, match):
    with pytest.raises(InputError, match=match):
        make_plan(**base_kwargs(**over))


def test_keyword_only():
    with pytest.raises(TypeError):
        make_plan(-35.0, 149.0)  # type: ignore[misc]


def test_turn_reversal_keeps_arcs_with_a_note(monkeypatch):
    from loiterpath.geo import LocalFrame
    from loiterpath.mission import planner

    frame = LocalFrame(HOME[0], HOME[1])
    slat, slon = frame.to_geodetic(0.0, 0.0)
    glat, glon = frame.to_geodetic(151.0, -50.0)
    kw = base_kwargs(start_lat=float(slat), start_lon=float(slon), heading_deg=152.0, sensor_lat=float(glat),
                     sensor_lon=float(glon), radius_m=150.0, loiter_alt_m=100.0)
    plan = make_plan(**kw)
    assert plan.path.word == "RL" and plan.encoding == "arcs"
    assert any("reverses its turn" in n for n in plan.notes)
    monkeypatch.setattr(planner, "REVERSALS_AS_WAYPOINTS", True)  # the former default
    assert make_plan(**kw).encoding == "waypoints"
    forced = make_plan(**kw, encoding="arcs")
    assert forced.encoding == "arcs" and any("reverses its turn" in n for n in forced.notes)


def test_sliver_arcs_are_dropped_before_encoding():
    from loiterpath.dubins.path import DubinsPath, Segment
    from loiterpath.mission.planner import _drop_sliver_arcs

    rho = 52.0
    p = DubinsPath((0.0, 0.0, 0.0), (Segment("R", 1e-4), Segment("L", rho * 3.3)), rho, "ccw")
    q = _drop_sliver_arcs(p)
    assert q.word == "L" and q.direction == "ccw"
    assert np.allclose(q.end[:2], p.end[:2], atol=1e-3)
    keep = DubinsPath((0.0, 0.0, 0.0), (Segment("R", rho * 0.2), Segment("L", rho * 3.3)), rho)
    assert _drop_sliver_arcs(keep) is keep


def _inside_start_turning_right(**over):
    """A start 90 m from the sensor heading east (as on a cw hold), where the shortest path to the
    250 m ccw circle turns left at once."""
    lat, lon = local_frame(SENSOR[0], SENSOR[1]).to_geodetic(40.0, 80.0)
    return base_kwargs(start_lat=float(lat), start_lon=float(lon), heading_deg=90.0, radius_m=250.0,
                       direction="ccw", turn_radius_m=53.0, airspeed_ms=22.0, bank_limit_deg=None, **over)


def test_a_plan_for_an_aircraft_in_a_turn_does_not_start_by_reversing_it():
    free = make_plan(**_inside_start_turning_right())
    kept = make_plan(**_inside_start_turning_right(turning="cw"))
    assert free.path.word.startswith("L")
    assert kept.path.word[0] in "RS" and kept.direction == "ccw"
    assert kept.expected_length_m > free.expected_length_m
    assert kept.extra["start_turning"] == "cw"
    assert any(n.startswith("start: the aircraft turns cw") for n in kept.notes)
    # turning the way the free path starts changes nothing
    same = make_plan(**_inside_start_turning_right(turning="ccw"))
    assert same.path.word == free.path.word and same.expected_length_m == pytest.approx(free.expected_length_m)


def test_turning_is_cw_ccw_or_none():
    with pytest.raises(InputError, match="turning must be"):
        make_plan(**_inside_start_turning_right(turning="right"))
