"""The loiter-exit ("heading lined up") rules of the navigator: ArduPlane master's (the default)
and the two older ones, selected by the simulator-only parameter SIM_LOIT_EXIT."""

from __future__ import annotations

import math

import pytest
from _flight_support import airborne_vehicle, fly, home_item, item, wp

from loiterpath.mission.items import MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM
from loiterpath.sim.l1 import L1Controller, compass_bearing_deg, wrap_180
from loiterpath.sim.navigator import LOITER_EXIT_45, LOITER_EXIT_MASTER, LOITER_EXIT_OLD, loiter_exit_rule

LOITER_SEQ = 1


def _mission(target_xy, radius=100.0):
    return [home_item(), item(MAV_CMD_NAV_LOITER_TURNS, 0.0, 0.0, param1=0.0, param3=radius, param4=1.0),
            wp(*target_xy), item(MAV_CMD_NAV_LOITER_UNLIM, *target_xy, param3=80.0)]


def _fly_to_exit(target_xy, rule, radius=100.0):
    """Start 400 m west of the loiter heading east; fly until the 0-turn loiter completes. Returns
    the vehicle and the flight."""
    v = airborne_vehicle(-400.0, radius, 0.0, params={"SIM_LOIT_EXIT": rule})  # cw at the top
    v.load_mission(_mission(target_xy, radius))
    v.set_mode(10)
    f = fly(v, until_s=300.0, stop=lambda veh, ev: any(e.kind == "reached" and e.seq == LOITER_SEQ for e in ev))
    assert any(e.kind == "reached" and e.seq == LOITER_SEQ for _, e in f.events)
    return v, f


def test_rule_selection():
    assert loiter_exit_rule({}) == LOITER_EXIT_MASTER
    assert loiter_exit_rule({"SIM_LOIT_EXIT": 1}) == LOITER_EXIT_45
    assert loiter_exit_rule({"SIM_LOIT_EXIT": 2.0}) == LOITER_EXIT_OLD
    assert loiter_exit_rule({"SIM_LOIT_EXIT": 7}) == LOITER_EXIT_MASTER


def test_master_exit_is_the_tangent_at_the_projected_position():
    target = (600.0, -900.0)
    v, f = _fly_to_exit(target, LOITER_EXIT_MASTER)
    nav_r = L1Controller.loiter_radius(100.0, v.ac.eas2tas, 0.0, v.nav.target_eas)
    x, y = f.x[-1], f.y[-1]
    d = math.hypot(x, y)
    px, py = x / d * nav_r, y / d * nav_r
    tangent = compass_bearing_deg(px, py) + 90.0  # clockwise
    bearing = compass_bearing_deg(target[0] - px, target[1] - py)
    assert abs(wrap_180(bearing - tangent)) <= 10.0 + 1.5  # crossed within the last 10 Hz step


def test_rules_differ_where_the_flown_and_nav_circles_differ():
    # the same mission: master measures from the (smaller) nav circle, so it leaves earlier
    target = (600.0, -900.0)
    _, f_master = _fly_to_exit(target, LOITER_EXIT_MASTER)
    _, f_old = _fly_to_exit(target, LOITER_EXIT_OLD)
    assert f_master.t[-1] < f_old.t[-1]


@pytest.mark.parametrize("rule,immediate", [(LOITER_EXIT_45, True), (LOITER_EXIT_OLD, False)])
def test_next_item_inside_the_circle(rule, immediate):
    # 90 m from the centre of a 100 m loiter: inside 0.99 R (4.5-era rule: leave at once once on
    # the circle) but outside 1.05 WP_LOITER_RAD = 84 m (older rule: wait for the heading)
    target = (0.0, 90.0)
    _, f = _fly_to_exit(target, rule)
    _, f_master = _fly_to_exit(target, LOITER_EXIT_MASTER)
    if immediate:
        assert f.t[-1] <= f_master.t[-1]
    heading = f.hdg[-1]
    bearing = compass_bearing_deg(target[0] - f.x[-1], target[1] - f.y[-1])
    if not immediate:
        assert abs(wrap_180(bearing - heading)) <= 10.0 + 3.0
