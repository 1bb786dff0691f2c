"""Encodings: item sequences, signs, params, no NaN, ArduPilot vs PX4, and the arc exits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loiterpath.dubins.path import DubinsPath, Segment
from loiterpath.errors import InputError
from loiterpath.geo import LocalFrame
from loiterpath.mission.encode import (
    EXIT_LEAD_DEG, EXIT_TARGET_DISTANCE_M, FINAL_REVERSAL_LEAD_DEG, REVERSAL_LEAD_DEG, Target, arcs_rows,
    check_encoding,
    default_encoding, encode,
)
from loiterpath.mission.items import (
    MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
)
from loiterpath.mission.loiter_model import LoiterModel
from loiterpath.mission.sampling import sample_waypoints

FRAME = LocalFrame(-35.363262, 149.175237)
MODEL = LoiterModel.for_l1_period(15.0)
ALT_AMSL = 684.0
ARC_CMD = 33.0
RHO = MODEL.flown_radius(ARC_CMD, ALT_AMSL)
NAV = MODEL.nav_radius(ARC_CMD, ALT_AMSL)
HOME = (-35.363262, 149.165237, 584.0)
WP, T18, T17, T19, RTL = (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM,
                          MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_RETURN_TO_LAUNCH)


def path_of(word, lengths, start=(-900.0, -400.0, 0.4)):
    return DubinsPath(start=start, segments=tuple(Segment(k, v) for k, v in zip(word, lengths)),
                      turn_radius=RHO, direction="cw")


def alt_at(s):
    return 100.0 + 0.01 * np.asarray(s, dtype=float)


def target(direction="cw", after="loiter", turns=2, commanded=110.0):
    return Target(center_xy=(0.0, 0.0), commanded_radius_m=commanded, direction=direction, turns=turns,
                  alt_m=120.0, after=after, loiter_time_s=95.0)


def encode_arcs(path, tgt=None, autopilot="ardupilot"):
    return encode(path, FRAME, tgt or target(), encoding="arcs", autopilot=autopilot, alt_at=alt_at,
                  home=HOME, arc_commanded_radius_m=ARC_CMD, arc_nav_radius_m=NAV)


def test_defaults_and_checks():
    assert default_encoding("ardupilot") == "arcs"
    assert default_encoding("px4") == "waypoints"
    assert check_encoding(None, "px4") == "waypoints"
    with pytest.raises(InputError, match="PX4"):
        check_encoding("arcs", "px4")
    with pytest.raises(InputError, match="encoding"):
        check_encoding("splines", "ardupilot")


def test_arcs_lsr_sequence_and_signs():
    enc = encode_arcs(path_of("LSR", [60.0, 300.0, 90.0]))
    cmds = [it.command for it in enc.mission.items]
    assert cmds == [WP, T18, WP, T18, WP, T18, T17]
    assert enc.roles == ("home", "arc", "straight-end", "arc", "arc-exit", "target-loiter", "hold-loiter")
    items = enc.mission.items
    assert items[1].param3 == -ARC_CMD and items[3].param3 == ARC_CMD  # L = ccw = negative
    assert items[1].param1 == 0 and items[1].param4 == 1  # 0 turns, xtrack from the exit point
    assert items[5].param1 == 2 and items[5].param3 == 110.0  # target: turns, cw positive
    assert items[6].param3 == 110.0 and (items[6].lat_deg, items[6].lon_deg) == (items[5].lat_deg, items[5].lon_deg)
    assert items[4].param2 > 0  # the exit marker completes at once
    # home placeholder, frames 6 elsewhere
    assert items[0].current and (items[0].lat_deg, items[0].lon_deg, items[0].alt_m) == HOME
    assert all(it.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT for it in items[1:])
    assert not any(it.has_nan() for it in items)


def test_arcs_ccc_sequence_has_an_exit_marker_after_every_arc():
    enc = encode_arcs(path_of("RLR", [80.0, 200.0, 50.0]))
    assert [it.command for it in enc.mission.items] == [WP, T18, WP, T18, WP, T18, WP, T18, T17]
    assert [r for r in enc.roles if r in ("arc", "arc-exit")] == ["arc", "arc-exit"] * 3
    signs = [np.sign(it.param3) for it, r in zip(enc.mission.items, enc.roles) if r == "arc"]
    assert signs == [1, -1, 1]


def test_arc_centres_and_junction_waypoints_are_the_path():
    path = path_of("LSL", [100.0, 300.0, 70.0])
    rows, pts = arcs_rows(path, alt_at, arc_commanded_radius_m=ARC_CMD, arc_nav_radius_m=NAV)
    centres = [c for c in path.arc_centers() if c is not None]
    got = [(x, y) for x, y, r in zip(rows.x, rows.y, rows.roles) if r == "arc"]
    assert np.allclose(got, centres)
    assert np.allclose(pts[:, :2], np.asarray(path.junctions[1:])[:, :2])
    assert np.allclose(pts[:, 2], alt_at(np.cumsum([s.length for s in path.segments])))


def _ardupilot_exit_angle(centre, direction_cw, flown, nav, start_phi, target_xy, max_sweep=2 * math.pi):
    """Where ArduPlane (master 2025, re-expressed) leaves a 0-turn LOITER_TURNS: the swept angle.

    The aircraft flies the flown circle; its position is projected onto the nav circle, and it exits
    once the tangent there is within 10 deg of the bearing to the target (outside the nav circle),
    or of the tangent at the target's bearing advanced by the chord angle (inside).
    """
    d = 1.0 if direction_cw else -1.0
    cx, cy = centre
    tx, ty = target_xy[0] - cx, target_xy[1] - cy
    tdist = math.hypot(tx, ty)
    step = math.radians(0.05)
    swept = step
    while swept < max_sweep:
        phi = start_phi - d * swept
        px, py = nav * math.cos(phi), nav * math.sin(phi)
        current = phi - d * math.pi / 2
        if tdist >= nav:
            want = math.atan2(ty - py, tx - px)
        else:
            seg = 2 * math.asin((nav - tdist) / (2 * nav))
            want = math.atan2(ty, tx) - d * (math.pi / 2 - seg)
        err = (want - current + math.pi) % (2 * math.pi) - math.pi
        if abs(err) <= math.radians(10.0):
            return swept
        swept += step
    return math.inf


def _old_exit_angle(centre, direction_cw, flown, start_phi, target_xy, wp_loiter_rad=80.0):
    """The older ArduPlane exit test (and the embedded simulator's): the aircraft's own ground course
    within 10 deg of its bearing to the next item; a next item within 1.05 WP_LOITER_RAD of the
    centre ends the loiter at once. The aircraft flies the flown circle (swept angle returned)."""
    d = 1.0 if direction_cw else -1.0
    cx, cy = centre
    if math.hypot(target_xy[0] - cx, target_xy[1] - cy) < 1.05 * wp_loiter_rad:
        return 0.0
    step = math.radians(0.05)
    swept = step
    while swept < 2 * math.pi:
        phi = start_phi - d * swept
        px, py = cx + flown * math.cos(phi), cy + flown * math.sin(phi)
        course = phi - d * math.pi / 2
        want = math.atan2(target_xy[1] - py, target_xy[0] - px)
        if abs((want - course + math.pi) % (2 * math.pi) - math.pi) <= math.radians(10.0):
            return swept
        swept += step
    return math.inf


@pytest.mark.parametrize("final", [None, "R", "L"])
@pytest.mark.parametrize("word,lengths", [("RLR", [80.0, 200.0, 50.0]), ("LSR", [60.0, 400.0, 90.0]),
                                          ("RSL", [150.0, 40.0, 120.0]), ("LR", [90.0, 130.0])])
def test_arc_exits_where_the_arc_ends(word, lengths, final):
    path = path_of(word, lengths)
    rows, _ = arcs_rows(path, alt_at, arc_commanded_radius_m=ARC_CMD, arc_nav_radius_m=NAV, final_turn=final)
    segs, poses, centres = path.segments, path.junctions, path.arc_centers()
    arc_rows = [i for i, r in enumerate(rows.roles) if r == "arc"]
    arc_segs = [i for i, s in enumerate(segs) if s.kind != "S"]
    for row, si in zip(arc_rows, arc_segs):
        nxt = row + 1  # the exit target is the next nav item
        cx, cy = centres[si]
        x0, y0, _ = poses[si]
        start_phi = math.atan2(y0 - cy, x0 - cx)
        sweep = segs[si].length / RHO
        swept = _ardupilot_exit_angle((cx, cy), segs[si].kind == "R", RHO, NAV, start_phi,
                                      (rows.x[nxt], rows.y[nxt]))
        early = math.degrees(sweep - swept)
        if rows.roles[nxt] == "arc-exit":
            # the marker sits between the flown and the nav circle: within a few degrees either way
            # of the arc's end, or of REVERSAL_LEAD_DEG before it when the next arc turns the other way
            # (a last arc: FINAL_REVERSAL_LEAD_DEG before it when the target circle turns the other way)
            reverses = si + 1 < len(segs) and segs[si + 1].kind not in ("S", segs[si].kind)
            want = REVERSAL_LEAD_DEG if reverses else 0.0
            if si == len(segs) - 1 and final is not None and final != segs[si].kind:
                want = FINAL_REVERSAL_LEAD_DEG
            assert abs(early - want) < 4.0, (word, si, early)
            late = math.degrees(_old_exit_angle((cx, cy), segs[si].kind == "R", RHO, start_phi,
                                                (rows.x[nxt], rows.y[nxt])) - sweep)
            assert abs(late + want) < 4.0, (word, si, late)
        else:
            # a straight follows: the exit comes early, by the nav/flown mismatch (the tangent
            # from the straight's end to the smaller nav circle) plus up to the 10 deg tolerance
            L = max(segs[si + 1].length, EXIT_TARGET_DISTANCE_M)  # the waypoint is pushed ahead
            d = math.hypot(RHO, L)
            mismatch = math.degrees(math.acos(NAV / d) - math.acos(RHO / d))
            assert mismatch <= early <= mismatch + EXIT_LEAD_DEG + 3.0, (word, si, early, mismatch)
            # the older test (bearing from the aircraft itself): up to the 10 deg tolerance early
            old_early = math.degrees(sweep - _old_exit_angle((cx, cy), segs[si].kind == "R", RHO, start_phi,
                                                             (rows.x[nxt], rows.y[nxt])))
            assert -0.5 <= old_early <= EXIT_LEAD_DEG + 0.5, (word, si, old_early)
            # ... and the line from the exit point to the straight's end cuts the corner by little
            sign = 1.0 if segs[si].kind == "R" else -1.0
            phi = start_phi - sign * swept
            ex, ey = cx + RHO * math.cos(phi), cy + RHO * math.sin(phi)
            jx, jy, _ = poses[si + 1]
            tx, ty = rows.x[nxt] - ex, rows.y[nxt] - ey
            cut = abs(tx * (jy - ey) - ty * (jx - ex)) / math.hypot(tx, ty)
            assert cut < 0.1 * RHO, (word, si, cut)


def test_marker_acceptance_covers_the_gap():
    path = path_of("RLR", [80.0, 200.0, 50.0])
    rows, _ = arcs_rows(path, alt_at, arc_commanded_radius_m=ARC_CMD, arc_nav_radius_m=NAV)
    for i, r in enumerate(rows.roles):
        if r == "arc-exit":
            si = [k for k, s in enumerate(path.segments) if s.kind != "S"][[j for j, q in enumerate(rows.roles[:i]) if q == "arc"].__len__() - 1]
            jx, jy, _ = path.junctions[si + 1]
            gap = math.hypot(rows.x[i] - jx, rows.y[i] - jy)
            assert rows.cmd[i][2] >= gap  # param2 acceptance radius


def test_straight_end_acceptance_lead_and_cap():
    from loiterpath.mission.encode import straight_end_acceptance_m

    assert straight_end_acceptance_m(0.0, ARC_CMD, RHO) == 0.0  # automatic
    assert straight_end_acceptance_m(11.3, ARC_CMD, RHO) == 11.0
    # capped so the loiter starts within 2.7 commanded radii of the arc centre
    cap = straight_end_acceptance_m(500.0, ARC_CMD, RHO)
    assert math.hypot(RHO, cap) <= 2.7 * ARC_CMD
    enc = encode(path_of("LSR", [60.0, 400.0, 90.0]), FRAME, target(), encoding="arcs", autopilot="ardupilot",
                 alt_at=alt_at, home=HOME, arc_commanded_radius_m=ARC_CMD, arc_nav_radius_m=NAV,
                 groundspeed_ms=22.0)
    ends = [it for it, r in zip(enc.mission.items, enc.roles) if r == "straight-end"]
    assert [it.param2 for it in ends] == [11.0]


def test_rtl_after():
    enc = encode_arcs(path_of("LSR", [60.0, 400.0, 90.0]), target(after="rtl"))
    last = enc.mission.items[-1]
    assert last.command == RTL and enc.roles[-1] == "rtl"
    assert (last.lat_deg, last.lon_deg, last.alt_m) == (0.0, 0.0, 0.0)


def test_ccw_target_is_negative():
    enc = encode_arcs(path_of("LSL", [60.0, 400.0, 90.0]), target(direction="ccw"))
    assert enc.mission.items[-2].param3 == -110.0 and enc.mission.items[-1].param3 == -110.0


def test_waypoints_encoding_ardupilot_and_px4():
    path = path_of("LSR", [60.0, 400.0, 90.0])
    smp = sample_waypoints(path, start_alt_m=100, target_alt_m=120, min_spacing_m=4.4)
    ap = encode(path, FRAME, target(), encoding="waypoints", autopilot="ardupilot", alt_at=alt_at,
                home=HOME, sampling=smp)
    px = encode(path, FRAME, target(), encoding="waypoints", autopilot="px4", alt_at=alt_at,
                home=HOME, sampling=smp)
    n = len(smp)
    assert [it.command for it in ap.mission.items] == [WP] + [WP] * n + [T18, T17]
    assert [it.command for it in px.mission.items] == [WP] * n + [T19, T17]
    assert not px.mission.has_home and ap.mission.has_home
    assert px.mission.items[-2].param1 == 95.0 and px.mission.items[-2].param3 == 110.0
    for m in (ap.mission, px.mission):
        assert not any(it.has_nan() for it in m.items)
    # the last waypoint is the arrival point
    lat, lon = px.mission.items[n - 1].lat_deg, px.mission.items[n - 1].lon_deg
    x, y = FRAME.to_local(lat, lon)
    assert math.hypot(x - path.end[0], y - path.end[1]) < 0.01
    assert np.allclose([it.alt_m for it in px.mission.items[:n]], smp.alt_m)
    # for a mission started in AUTO, the path's start comes first (autopilot's acceptance)
    auto = encode(path, FRAME, target(), encoding="waypoints", autopilot="px4", alt_at=alt_at,
                  home=HOME, sampling=smp, start_waypoint=True)
    assert auto.roles[0] == "path-start" and len(auto.mission.items) == n + 3
    x0, y0 = FRAME.to_local(auto.mission.items[0].lat_deg, auto.mission.items[0].lon_deg)
    assert math.hypot(x0 - path.start[0], y0 - path.start[1]) < 0.01 and auto.mission.items[0].param2 == 0.0


def test_path_start_waypoint_before_a_first_line():
    """By default only a first straight gets the path's start before it; True: any first waypoint
    leg (a corner too); never before a first loiter; False: never."""
    kw = dict(encoding="arcs", autopilot="ardupilot", alt_at=alt_at, home=HOME,
              arc_commanded_radius_m=ARC_CMD, arc_nav_radius_m=NAV)
    straight = path_of("SR", [300.0, 90.0])
    assert encode(straight, FRAME, target(), **kw).roles[:3] == ("home", "path-start", "straight-end")
    assert "path-start" not in encode(straight, FRAME, target(), start_waypoint=False, **kw).roles
    corner = path_of("RSR", [0.2 * RHO, 400.0, 90.0])  # an 11 deg first arc: a corner waypoint
    assert encode(corner, FRAME, target(), **kw).roles[1] == "arc-corner"
    assert encode(corner, FRAME, target(), start_waypoint=True, **kw).roles[1:3] == ("path-start", "arc-corner")
    loiter = path_of("LSR", [60.0, 400.0, 90.0])
    assert "path-start" not in encode(loiter, FRAME, target(), start_waypoint=True, **kw).roles


def test_arcs_refused_for_px4():
    with pytest.raises(InputError, match="PX4"):
        encode_arcs(path_of("LSR", [60.0, 400.0, 90.0]), autopilot="px4")


def test_a_long_straight_after_an_arc_is_anchored_on_the_planned_line():
    """Reproduction (ArduPlane SITL, 8 m/s): ArduPlane tracks the leg after a loiter from where it
    left it, so a first arc flown 36 m wide put the whole 1,043 m straight off, converging only at
    its end (21 m RMS). A waypoint on the line 200 m past the arc ends that leg there."""
    from loiterpath.mission.encode import ANCHOR_MIN_STRAIGHT_M, EXIT_TARGET_DISTANCE_M

    path = path_of("LSR", [60.0, 1000.0, 90.0])
    enc = encode_arcs(path)
    assert enc.roles == ("home", "arc", "straight-anchor", "straight-end", "arc", "arc-exit", "target-loiter",
                         "hold-loiter")
    anchor = enc.mission.items[2]
    ax, ay = (float(v) for v in FRAME.to_local(anchor.lat_deg, anchor.lon_deg))
    x1, y1, th1 = path.junctions[1]  # the straight's start
    along = (ax - x1) * math.cos(th1) + (ay - y1) * math.sin(th1)
    across = -(ax - x1) * math.sin(th1) + (ay - y1) * math.cos(th1)
    assert along == pytest.approx(EXIT_TARGET_DISTANCE_M, abs=0.01) and abs(across) < 0.01
    assert anchor.param2 == pytest.approx(0.5 * EXIT_TARGET_DISTANCE_M, abs=1.0)  # onto the line half-way
    # shorter straights keep the far end as the exit target
    short = encode_arcs(path_of("LSR", [60.0, ANCHOR_MIN_STRAIGHT_M - 1.0, 90.0]))
    assert "straight-anchor" not in short.roles
