"""The hand-over flow's steps, each alone (loiterpath.flow): clock, freshness, wind, moment, sanity."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from link_support import HOME

from loiterpath.errors import OperationError
from loiterpath.flow.handover import keep_running_hold, position_at, start_error
from loiterpath.flow.linkmodel import LinkModel
from loiterpath.flow.moment import HoldCircle, fit_hold, predict_on_hold
from loiterpath.flow.observe import AircraftState, VehicleClock, check_fresh, fit_clock, measure_state
from loiterpath.flow.sanity import check_plan, path_length_bound_m
from loiterpath.flow.wind import choose_wind, wind_from_message
from loiterpath.geo import WGS84, LocalFrame
from loiterpath.mission.items import Mission, MissionItem


def _s(t, w, lat=HOME[0], lon=HOME[1], course=90.0, v=23.0):
    c = math.radians(course)
    return SimpleNamespace(time_s=t, received_s=w, lat_deg=lat, lon_deg=lon, alt_rel_m=100.0, alt_amsl_m=684.0,
                           course_deg=course, groundspeed_ms=v, vn_ms=v * math.cos(c), ve_ms=v * math.sin(c),
                           vd_ms=0.0, airspeed_ms=v, mode="GUIDED")


# ----------------------------------------------------------------------------- the vehicle clock
def test_clock_rate_and_offset_from_the_least_delayed_sample():
    # vehicle runs 20x; every sample arrives 5 ms late, one of them 50 ms late
    samples = [_s(20.0 * (0.1 * k), 0.1 * k + 0.005 + (0.045 if k == 4 else 0.0)) for k in range(10)]
    clock = fit_clock(samples)
    assert clock.rate == pytest.approx(20.0, rel=0.01)
    # the envelope: vehicle time at reception of the least-delayed samples
    assert clock.vehicle_at(0.105) == pytest.approx(2.0, abs=0.05)
    assert clock.wall_at(clock.vehicle_at(3.0)) == pytest.approx(3.0)
    down = clock.with_downlink(0.005)
    assert down.vehicle_at(0.1) == pytest.approx(2.0, abs=0.05)


def test_queued_telemetry_is_refused():
    """Reproduction (issue 14): telemetry left queued on a TCP link is read in one burst, stamped
    "received now": 30 s of vehicle time in 20 ms of wall time. Not a clock to plan from."""
    burst = [_s(0.1 * k, 100.0 + 0.0001 * k) for k in range(300)]
    with pytest.raises(OperationError, match="stale|span only"):
        fit_clock(burst)
    spread = [_s(0.1 * k, 100.0 + 0.001 * k) for k in range(300)]  # 0.3 s wall: 100x
    clock = fit_clock(spread)
    assert clock.rate == pytest.approx(100.0, rel=0.01)
    # half of it queued, half live: the halves disagree
    mixed = [_s(0.1 * k, 100.0 + 0.0001 * k) for k in range(200)] + [
        _s(20.0 + 0.1 * k, 100.02 + 0.1 * k) for k in range(1, 20)]
    with pytest.raises(OperationError, match="unsteady|outside|queued"):
        fit_clock(mixed)


def test_clock_going_backwards_is_a_reboot():
    with pytest.raises(OperationError, match="backwards"):
        fit_clock([_s(5.0, 0.0), _s(5.1, 0.1), _s(0.1, 0.2), _s(0.2, 0.3)])


def test_freshness():
    st_ = measure_state([_s(0.0, 10.0), _s(1.0, 10.1), _s(2.0, 10.2)])
    check_fresh(st_, now_s=10.3)
    with pytest.raises(OperationError, match="old"):
        check_fresh(st_, now_s=11.0)


# ----------------------------------------------------------------------------- wind
def test_ardupilot_wind_is_the_direction_it_blows_from():
    m = SimpleNamespace(get_type=lambda: "WIND", direction=270.0, speed=8.0, speed_z=0.0)
    w = wind_from_message(m)
    assert w.east_ms == pytest.approx(8.0) and w.north_ms == pytest.approx(0.0, abs=1e-9)
    assert w.from_deg == pytest.approx(270.0)
    px4 = SimpleNamespace(get_type=lambda: "WIND_COV", wind_x=-3.0, wind_y=4.0)
    w2 = wind_from_message(px4)
    assert (w2.east_ms, w2.north_ms) == (4.0, -3.0) and w2.source == "PX4 WIND_COV"


def test_given_wind_wins_and_absence_is_said():
    m = SimpleNamespace(get_type=lambda: "WIND", direction=90.0, speed=5.0, speed_z=0.0)
    assert choose_wind((1.0, 2.0), m).source == "given"
    assert choose_wind(None, m).vector == pytest.approx((-5.0, 0.0))
    none = choose_wind(None, None)
    assert none.vector == (0.0, 0.0) and "no wind estimate" in none.source


# ----------------------------------------------------------------------------- the hold
def _circle_samples(cx_e, cy_n, r, cw, n, v=23.0, wind=(0.0, 0.0), t0=0.0):
    frame = LocalFrame(HOME[0], HOME[1])
    out, phi, t = [], math.pi / 2, t0
    sign = -1.0 if cw else 1.0
    for _ in range(n):
        x, y = cx_e + r * math.cos(phi), cy_n + r * math.sin(phi)
        lat, lon = frame.to_geodetic(x, y)
        hd = phi + sign * math.pi / 2
        tx, ty = math.cos(hd), math.sin(hd)
        gs = wind[0] * tx + wind[1] * ty + math.sqrt(v * v - (wind[0] * ty - wind[1] * tx) ** 2)
        out.append(_s(t, t / 20.0, float(lat), float(lon), (90.0 - math.degrees(hd)) % 360.0, gs))
        for _ in range(20):  # fine steps: the truth, not the predictor's own scheme
            h = phi + sign * math.pi / 2
            tx, ty = math.cos(h), math.sin(h)
            g = wind[0] * tx + wind[1] * ty + math.sqrt(v * v - (wind[0] * ty - wind[1] * tx) ** 2)
            phi += sign * g * 0.005 / r
        t += 0.1
    return out


@settings(max_examples=25, deadline=None)
@given(r=st.floats(60.0, 300.0), cw=st.booleans(), we=st.floats(-8.0, 8.0), wn=st.floats(-8.0, 8.0),
       ahead=st.floats(0.5, 30.0))
def test_prediction_on_a_hold_in_wind_matches_the_flown_circle(r, cw, we, wn, ahead):
    steps = int(round(ahead / 0.1))
    track = _circle_samples(200.0, -100.0, r, cw, 300 + steps, wind=(we, wn))
    seen = track[:300]
    hold = fit_hold(seen)
    assert hold is not None and hold.cw is cw and hold.radius_m == pytest.approx(r, rel=1e-3)
    st_ = measure_state(seen[-10:])
    pose = predict_on_hold(hold, st_, 23.0, (we, wn), track[299 + steps].time_s - st_.time_s)
    truth = track[299 + steps]
    _, _, d = WGS84.inv(truth.lon_deg, truth.lat_deg, pose.lon_deg, pose.lat_deg)
    assert d < 1.0
    assert abs((pose.heading_deg - truth.course_deg + 180) % 360 - 180) < 1.0


def test_straight_flight_is_no_hold():
    frame = LocalFrame(HOME[0], HOME[1])
    line = []
    for k in range(50):
        lat, lon = frame.to_geodetic(23.0 * 0.1 * k, 0.0)
        line.append(_s(0.1 * k, 0.005 * k, float(lat), float(lon), 90.0))
    assert fit_hold(line) is None


# ----------------------------------------------------------------------------- the link model
def test_link_model_covers_and_learns():
    m = LinkModel(exchange_s=0.01, rtt_cmd_s=0.01)
    assert m.upload_s(8) == pytest.approx(0.19)
    assert m.worst_upload_s(8) > 2 * m.upload_s(8)
    slower = m.learn_upload(8, 0.95)
    assert slower.exchange_s == pytest.approx(0.05) and slower.upload_s(8) == pytest.approx(0.95)
    assert m.learn_upload(8, 0.01).exchange_s == 0.01  # never faster than measured
    given = LinkModel(0.01, 0.01, given_s=0.3)
    assert given.worst_upload_s(8) == 0.3 and given.learn_upload(8, 0.2).given_s == 0.3
    overran = given.learn_upload(8, 0.5)  # the given figure proved wrong: the measured model, with margin
    assert overran.given_s is None and overran.worst_upload_s(8) > 2 * 0.5


# ----------------------------------------------------------------------------- sanity
def _plan(start_lat, start_lon, length_m, turn_r=50.0, circle_r=150.0):
    return SimpleNamespace(start_lat=start_lat, start_lon=start_lon, expected_length_m=length_m,
                           circle_radius_m=circle_r, turn_radius_m=turn_r)


def test_a_plan_from_a_stale_state_is_refused():
    """Reproduction (issue 14): a 20 km path to a sensor 1.5 km away, from a stale pose."""
    state = measure_state([_s(0.0, 0.0), _s(0.1, 0.1), _s(0.2, 0.2)])
    moment = SimpleNamespace(vehicle_s=2.2)
    lon_s, lat_s, _ = WGS84.fwd(HOME[1], HOME[0], 0.0, 1500.0)
    near = WGS84.fwd(HOME[1], HOME[0], 90.0, 46.0)
    check_plan(_plan(near[1], near[0], 1600.0), state, moment, sensor_lat=lat_s, sensor_lon=lon_s)
    with pytest.raises(OperationError, match="longer|needed"):
        check_plan(_plan(near[1], near[0], 20000.0), state, moment, sensor_lat=lat_s, sensor_lon=lon_s)
    far = WGS84.fwd(HOME[1], HOME[0], 90.0, 2000.0)
    with pytest.raises(OperationError, match="stale"):
        check_plan(_plan(far[1], far[0], 1600.0), state, moment, sensor_lat=lat_s, sensor_lon=lon_s)
    with pytest.raises(OperationError, match="clock"):
        check_plan(_plan(near[1], near[0], 1600.0), state, SimpleNamespace(vehicle_s=5000.0),
                   sensor_lat=lat_s, sensor_lon=lon_s)


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-3000, 3000), y=st.floats(-3000, 3000), th=st.floats(-math.pi, math.pi),
       r=st.floats(20, 400), rho=st.floats(10, 200))
def test_the_length_bound_is_never_below_the_exact_optimum(x, y, th, r, rho):
    from loiterpath.dubins import shortest_path_to_circle

    path = shortest_path_to_circle((x, y, th), (0.0, 0.0), r, rho, direction="either")
    assert path.length <= path_length_bound_m(math.hypot(x, y), r, rho)


# ----------------------------------------------------------------------------- the hand-over mission
def _item(cmd, lat=HOME[0], lon=HOME[1], p3=0.0):
    return MissionItem(cmd, frame=6, lat_deg=lat, lon_deg=lon, alt_m=100.0, param3=p3)


def test_running_hold_is_kept_at_its_index():
    home = MissionItem(16, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=584.0)
    running = Mission((home, _item(22), _item(16, HOME[0] + 0.01), _item(17, HOME[0] + 0.01, p3=100.0)),
                      autopilot="ardupilot")
    plan = Mission((home, _item(18, HOME[0] + 0.001), _item(18, HOME[0] + 0.02, p3=150.0),
                    _item(17, HOME[0] + 0.02, p3=150.0)), autopilot="ardupilot")
    kept = keep_running_hold(plan, running, 3, in_auto=True)
    assert kept.first_seq == 4 and kept.kept_items == 3
    assert kept.mission.items[:4] == running.items and kept.mission.items[4:] == plan.items[1:]
    # not in AUTO, or not on a hold: the plan as it is
    assert keep_running_hold(plan, running, 3, in_auto=False).mission is plan
    assert keep_running_hold(plan, running, 2, in_auto=True).first_seq == 1


def test_start_error_along_and_across():
    frame = LocalFrame(HOME[0], HOME[1])
    track = []
    for k in range(10):
        lat, lon = frame.to_geodetic(23.0 * k, 3.0)  # flying east, 3 m north of the line
        track.append(_s(float(k), float(k), float(lat), float(lon), 90.0))
    err = start_error(track, 2.5, HOME[0], HOME[1] + 0.0, 90.0)
    assert err.along_m == pytest.approx(57.5, abs=0.1) and err.cross_m == pytest.approx(-3.0, abs=0.1)
    assert position_at(track, 99.0) is None


class _JitteryLink:
    """Feeds an Observer position samples as a 0.1-0.3 s radio would deliver them, one per recv()."""

    def __init__(self, observer, rate, seed, burst=False):
        import random

        self.obs, self.rate, self.rng = observer, rate, random.Random(seed)
        self.k, self.burst, self.now = 0, burst, 1000.0

    def recv(self, timeout_s):
        self.k += 1
        t = self.k * 0.1
        self.now += 0.1 / self.rate
        w = (100.0 + 0.0001 * self.k) if self.burst else self.now + 0.1 + 0.2 * self.rng.random()
        if not self.obs.samples or t > self.obs.samples[-1].time_s:
            self.obs.samples.append(_s(t, w))
        return None


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10**6), rate=st.sampled_from([1.0, 5.0]))
def test_the_flow_observes_a_jittery_radio_until_its_clock_is_known(seed, rate):
    """Reproduction (bench_handover radio cell, 0.1-0.3 s delay): 2 of 5 flights were refused as an
    unsteady clock from a 0.5 s window. The flow now observes longer until the rate is pinned."""
    from loiterpath.flow.session import CLOCK_WINDOW_MAX_S, RATE_SE_TARGET, observe_clock

    obs = SimpleNamespace(samples=[])
    link = _JitteryLink(obs, rate, seed)

    def wait_samples(link_, count, *, after_s=0.0, span_s=0.0, timeout_s=5.0):
        while len([s for s in obs.samples if s.received_s > after_s]) < count:
            link_.recv(0.05)

    obs.wait_samples = wait_samples
    for _ in range(6):
        link.recv(0.0)
    clock = observe_clock(link, obs, 0.0)
    span = obs.samples[-1].received_s - obs.samples[0].received_s
    assert clock.rate_se <= RATE_SE_TARGET * clock.rate or span >= CLOCK_WINDOW_MAX_S
    assert abs(clock.rate - rate) <= 4.0 * clock.rate_se + 0.02 * rate  # within 4 standard errors


@pytest.mark.parametrize("cw", [True, False])
def test_a_pose_on_a_hold_says_which_way_the_aircraft_turns(cw):
    track = _circle_samples(200.0, -100.0, 120.0, cw, 300)
    hold = fit_hold(track)
    pose = predict_on_hold(hold, measure_state(track[-10:]), 23.0, (0.0, 0.0), 2.0)
    assert pose.turning == ("cw" if cw else "ccw")


def test_a_straight_pose_turns_no_way():
    from loiterpath.flow.moment import predict_pose

    assert predict_pose(HOME[0], HOME[1], 100.0, 90.0, 23.0, 0.2, 3.0).turning is None
    assert predict_pose(HOME[0], HOME[1], 100.0, 90.0, 23.0, 10.0, 3.0).turning == "cw"
    assert predict_pose(HOME[0], HOME[1], 100.0, 90.0, 23.0, -10.0, 3.0).turning == "ccw"


# ----------------------------------------------------------------------------- re-timing the switch
@settings(max_examples=20, deadline=None)
@given(cw=st.booleans(), we=st.floats(-8.0, 8.0), wn=st.floats(-8.0, 8.0), tas_error=st.floats(-0.7, 0.7))
def test_the_switch_is_retimed_to_when_the_aircraft_reaches_the_plans_start(cw, we, wn, tas_error):
    """Reproduction (ArduPlane SITL, holds in 8 m/s): a moment chosen 12 s ahead on a hold with the
    true airspeed off by a few tenths (it varies round the hold) puts the plan's start metres from
    where the aircraft is then. Re-timed from a state 1 s before the moment, the switch comes when
    the aircraft is there."""
    from loiterpath.flow.moment import retime_moment

    track = _circle_samples(200.0, -100.0, 110.0, cw, 600, wind=(we, wn))
    seen = track[:300]
    hold = fit_hold(seen)
    first = measure_state(seen[-10:])
    horizon = 12.0
    start = predict_on_hold(hold, first, 23.0 + tas_error, (we, wn), horizon)  # the plan's start
    moment_s = first.time_s + horizon
    late = measure_state(track[300 + 100 - 10:300 + 100])  # 1 s before the moment
    t = retime_moment(late, hold, 23.0, (we, wn), start.lat_deg, start.lon_deg, moment_s)

    def truth_at(ts):
        k = min(int(ts / 0.1), len(track) - 2)
        a = ts / 0.1 - k
        frame = LocalFrame(start.lat_deg, start.lon_deg)
        p0, p1 = (frame.to_local(track[j].lat_deg, track[j].lon_deg) for j in (k, k + 1))
        return math.hypot(float(p0[0]) * (1 - a) + float(p1[0]) * a, float(p0[1]) * (1 - a) + float(p1[1]) * a)

    assert t is not None and abs(t - moment_s) <= 1.5
    assert truth_at(t) < 0.5
    assert truth_at(t) <= truth_at(moment_s) + 0.05  # never worse than the moment (to centimetres)
    if abs(tas_error) > 0.3:  # the moment itself was metres off
        assert truth_at(moment_s) > 2.0


def test_a_start_the_aircraft_does_not_pass_keeps_the_moment():
    from loiterpath.flow.moment import predict_pose, retime_moment

    frame = LocalFrame(HOME[0], HOME[1])
    line = []
    for k in range(50):
        lat, lon = frame.to_geodetic(23.0 * 0.1 * k, 0.0)
        line.append(_s(0.1 * k, 0.005 * k, float(lat), float(lon), 90.0, 23.0))
    state = measure_state(line[-10:])
    on = predict_pose(state.lat_deg, state.lon_deg, 100.0, 90.0, 23.0, 0.0, 3.0)
    assert retime_moment(state, None, None, (0.0, 0.0), on.lat_deg, on.lon_deg, state.time_s + 3.4) == \
        pytest.approx(state.time_s + 3.0, abs=0.01)
    lat, lon = frame.to_geodetic(23.0 * 4.9 + 23.0 * 3.0, 30.0)  # 30 m to the side of the line
    assert retime_moment(state, None, None, (0.0, 0.0), float(lat), float(lon), state.time_s + 3.0) is None
    lat, lon = frame.to_geodetic(23.0 * 4.9 + 23.0 * 6.0, 0.0)  # on the line, 3 s beyond the window
    assert retime_moment(state, None, None, (0.0, 0.0), float(lat), float(lon), state.time_s + 1.0) is None
