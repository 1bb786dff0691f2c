"""The ground-station flow and the link CLIs: pure helpers, the protocol peer, the embedded simulator."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from link_support import HOME, make_mission

from loiterpath.cli import main
from loiterpath.fly import (estimate_latency, loiter_lap_time_s, measure_state, measured_true_airspeed, on_circle,
                            predict_pose)
from loiterpath.geo import WGS84


def test_predict_straight():
    p = predict_pose(HOME[0], HOME[1], 100.0, 90.0, 20.0, 0.0, 10.0)
    az, _, d = WGS84.inv(HOME[1], HOME[0], p.lon_deg, p.lat_deg)
    assert d == pytest.approx(200.0, rel=1e-6) and az == pytest.approx(90.0, abs=0.01)
    assert p.heading_deg == pytest.approx(90.0)


@pytest.mark.parametrize("rate", [9.0, -9.0])
def test_predict_arc(rate):
    v = 20.0
    r = v / math.radians(abs(rate))
    quarter = 90.0 / abs(rate)
    p = predict_pose(HOME[0], HOME[1], 100.0, 0.0, v, rate, quarter)
    az, _, d = WGS84.inv(HOME[1], HOME[0], p.lon_deg, p.lat_deg)
    assert d == pytest.approx(r * math.sqrt(2), rel=1e-3)  # chord of a quarter circle
    assert az == pytest.approx(45.0 if rate > 0 else -45.0, abs=0.1)
    assert p.heading_deg == pytest.approx(90.0 if rate > 0 else 270.0)
    full = predict_pose(HOME[0], HOME[1], 100.0, 0.0, v, rate, 4 * quarter)
    assert WGS84.inv(HOME[1], HOME[0], full.lon_deg, full.lat_deg)[2] < 1e-3


def _sample(t, lat, lon, course, v=20.0, wall=None):
    return SimpleNamespace(time_s=t, received_s=t / 20.0 if wall is None else wall, lat_deg=lat, lon_deg=lon,
                           alt_rel_m=100.0, alt_amsl_m=684.0, course_deg=course % 360.0, groundspeed_ms=v,
                           airspeed_ms=v, mode="LOITER")


def test_measure_state_turn_rate_and_clock():
    samples = [_sample(t * 0.5, HOME[0], HOME[1], 350.0 + 6.0 * t * 0.5) for t in range(10)]  # crosses 360
    st = measure_state(samples)
    assert st.turn_rate_dps == pytest.approx(6.0)
    assert st.clock_rate == pytest.approx(20.0)
    assert st.groundspeed_ms == pytest.approx(20.0)


def test_measured_true_airspeed_removes_the_wind():
    # circling at 23.5 m/s true in a 5 m/s wind from the west (blowing east): ground speed varies
    tas, wind = 23.5, (5.0, 0.0)
    samples = []
    for k in range(36):
        h = math.radians(10.0 * k)  # compass heading of the air velocity
        ve, vn = tas * math.sin(h) + wind[0], tas * math.cos(h) + wind[1]
        samples.append(SimpleNamespace(vn_ms=vn, ve_ms=ve, vd_ms=0.0, course_deg=0.0, groundspeed_ms=0.0))
    assert measured_true_airspeed(samples, wind) == pytest.approx(tas, rel=1e-12)
    # without vn/ve: ground speed and course; and the vertical speed counts
    calm = [_sample(0.0, HOME[0], HOME[1], 45.0, v=20.0)]
    assert measured_true_airspeed(calm) == pytest.approx(20.0)
    climbing = [SimpleNamespace(vn_ms=16.0, ve_ms=0.0, vd_ms=-12.0)]
    assert measured_true_airspeed(climbing) == pytest.approx(20.0)
    assert measured_true_airspeed([]) is None
    assert measured_true_airspeed([_sample(0.0, HOME[0], HOME[1], 0.0, v=1.0)]) is None  # not flying


def test_on_circle():
    lon, lat, _ = WGS84.fwd(HOME[1], HOME[0], 0.0, 100.0)  # north of the centre
    assert on_circle(_sample(0, lat, lon, 90.0), HOME[0], HOME[1], 100.0, "cw")
    assert not on_circle(_sample(0, lat, lon, 90.0), HOME[0], HOME[1], 100.0, "ccw")
    assert on_circle(_sample(0, lat, lon, 270.0), HOME[0], HOME[1], 100.0, "ccw")
    assert not on_circle(_sample(0, lat, lon, 90.0), HOME[0], HOME[1], 150.0, "cw")


def _plan(wind=(0.0, 0.0), after="loiter"):
    from loiterpath.mission import make_plan

    return make_plan(start_lat=HOME[0], start_lon=HOME[1], start_alt_m=100.0, heading_deg=0.0,
                     sensor_lat=HOME[0] + 0.01, sensor_lon=HOME[1] + 0.005, radius_m=150.0, loiter_alt_m=100.0,
                     airspeed_ms=22.0, bank_limit_deg=45.0, wind_ms=wind, after=after, home=(*HOME[:2], 584.0))


def test_loiter_lap_time_is_wind_aware():
    calm, windy = _plan(), _plan(wind=(8.0, 0.0))
    v = calm.extra["true_airspeed_ms"]
    assert loiter_lap_time_s(calm) == pytest.approx(2 * math.pi * calm.circle_radius_m / v, rel=1e-3)
    assert loiter_lap_time_s(windy) > 1.05 * 2 * math.pi * windy.circle_radius_m / v  # slower in wind
    # without the planner's value the ground speed is integrated around the circle: the same time
    bare = SimpleNamespace(extra={"true_airspeed_ms": v}, airspeed_ms=windy.airspeed_ms, groundspeed_ms=1.0,
                           wind_ms=windy.wind_ms, circle_radius_m=windy.circle_radius_m)
    assert loiter_lap_time_s(bare) == pytest.approx(windy.extra["loiter_turn_time_s"], rel=2e-3)


def test_hold_follows_the_target_loiter():
    from loiterpath.fly import _hold_follows, loiter_item_index

    for after, hold in (("loiter", True), ("rtl", False)):
        plan = _plan(after=after)
        seq = loiter_item_index(plan.mission, HOME[0] + 0.01, HOME[1] + 0.005)
        assert _hold_follows(plan.mission, seq) is hold


def test_latency_model_terms():
    est = estimate_latency(0.002, 0.004, 7, 0.001, 0.003)
    assert est.transfer_s == pytest.approx(17 * 0.002)
    assert est.switch_s == pytest.approx(1.5 * 0.004)  # set current + half the mode command
    assert est.total_s == pytest.approx(0.003 + 0.001 + 0.034 + 0.006)
    assert estimate_latency(0.002, 0.004, 7, 0.001, 0.003, already_auto=True).switch_s == pytest.approx(0.002)


# ----------------------------------------------------------------------------- CLIs on the peer
def test_cli_upload_download(peer_factory, tmp_path, capsys):
    from loiterpath import files

    peer = peer_factory()
    src = tmp_path / "m.waypoints"
    files.write(make_mission(6), src)
    rc = main(["upload", str(src), "--connect", peer.connection_string, "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0 and "verified by download" in out
    assert len(peer.stored_mission()) == 6
    dst = tmp_path / "back.waypoints"
    rc = main(["download", "--connect", peer.connection_string, "-o", str(dst), "--quiet"])
    assert rc == 0 and dst.exists()
    back = files.read_mission(dst)
    assert len(back.items) == 7


def test_cli_upload_rejected_says_partial(peer_factory, tmp_path, capsys):
    from loiterpath import files

    peer = peer_factory(error_at_item=(2, 8))
    src = tmp_path / "m.waypoints"
    files.write(make_mission(5), src)
    rc = main(["upload", str(src), "--connect", peer.connection_string, "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "MAV_MISSION_INVALID_PARAM3" in err and "partial" in err


def test_cli_no_heartbeat(tmp_path, capsys):
    from loiterpath import files

    src = tmp_path / "m.waypoints"
    files.write(make_mission(3), src)
    rc = main(["upload", str(src), "--connect", "udpin:127.0.0.1:0", "--timeout", "0.5"])
    err = capsys.readouterr().err
    assert rc == 1 and "no vehicle HEARTBEAT" in err and "not changed" in err


def test_cli_bad_input_exit_2(tmp_path, capsys):
    assert main(["upload", str(tmp_path / "missing.waypoints"), "--connect", "udpin:127.0.0.1:0"]) == 2
    assert main(["fly", "--connect", "udpin:127.0.0.1:0", "--sensor", "nonsense", "--radius", "100",
                 "--alt", "100"]) == 2


def test_fly_rejected_upload_is_failure(peer_factory):
    from loiterpath.fly import fly_to_sensor
    from loiterpath.link import Rejected, connect

    peer = peer_factory(error_at_item=(1, 5), speed_ms=22.0)
    with connect(peer.connection_string, timeout_s=5) as link:
        with pytest.raises(Rejected) as ei:
            fly_to_sensor(link, sensor_lat=HOME[0] + 0.01, sensor_lon=HOME[1] + 0.005, radius_m=120,
                          loiter_alt_m=100, state_window_s=0.5)
    assert ei.value.mission_may_be_partial


def test_fly_on_peer(peer_factory, tmp_path):
    """The whole flow against the crude point-mass peer: verified upload, switch, recording.

    The peer is no flight model (it circles at the commanded radius), so no capture is asserted."""
    from loiterpath.fly import fly_to_sensor
    from loiterpath.link import connect

    peer = peer_factory(speed_ms=22.0, speedup=30.0, telemetry_hz=30.0)
    with connect(peer.connection_string, timeout_s=5) as link:
        res = fly_to_sensor(link, sensor_lat=HOME[0] + 0.008, sensor_lon=HOME[1] + 0.004, radius_m=150,
                            loiter_alt_m=100, direction="cw", until="capture", check=False, capture_timeout_s=20.0,
                            record_tlog=tmp_path / "t.tlog", state_window_s=0.5)
    assert res.upload.verified and res.plan.direction == "cw"
    assert peer.mode == 10 and peer.current_seq >= 1
    assert res.track_path.exists()
    assert res.latency.source == "measured" and res.latency.rtt_s > 0


# ----------------------------------------------------------------------------- the embedded simulator
sim = pytest.importorskip("loiterpath.sim")


@pytest.fixture
def simulator():
    try:
        handle = sim.start_simulator(home=HOME, speedup=20.0, airborne=(HOME[0], HOME[1], 100.0, 90.0))
    except Exception as exc:  # the flight model may not be installed yet
        pytest.skip(f"embedded simulator unavailable: {exc}")
    yield handle
    handle.stop()


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_fly_on_simulator(simulator, tmp_path, direction):
    from loiterpath.fly import fly_to_sensor
    from loiterpath.link import connect

    with connect(simulator.connection_string, timeout_s=5) as link:
        res = fly_to_sensor(link, sensor_lat=HOME[0] + 0.012, sensor_lon=HOME[1] + 0.006, radius_m=120,
                            loiter_alt_m=100, direction=direction, turns=1, record_tlog=tmp_path / "f.tlog")
    assert res.upload.verified
    assert res.captured and res.plan.direction == direction
    assert res.state.clock_rate > 5  # the simulator runs faster than real time and the flow measured it
    assert res.latency.calibration == "download"  # timed by reading the vehicle's mission (no side effect)
    assert res.start_error is not None and res.start_error.distance_m <= 15.0  # 5 m: bench_handover.py
    assert res.report.metrics.loiter.turns_completed >= 1.0  # followed the LOITER_TURNS to its end
    assert res.report is not None and res.report.metrics is not None
    from loiterpath.check import read_track
    track = read_track(res.track_path)
    assert len(track.t_s) > 100


def test_cli_fly_on_simulator(simulator, tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["fly", "--connect", simulator.connection_string, "--sensor=%f,%f" % (HOME[0] + 0.01, HOME[1]),
               "--radius", "120", "--alt", "100", "--direction", "cw", "--out", str(out), "--quiet"])
    text = capsys.readouterr().out
    assert rc in (0, 1)  # 1 only if the checker failed the track
    assert "verified" in text and "captured" in text
    for name in ("plan.json", "mission.waypoints", "mission.plan", "track.tlog", "report.json"):
        assert (out / name).exists(), name


def test_tcp_connection_to_simulator():
    from loiterpath.link import connect, download, upload

    try:
        handle = sim.start_simulator(home=HOME, speedup=5.0, listen="tcp:127.0.0.1:0",
                                     airborne=(HOME[0], HOME[1], 100.0, 90.0))
    except Exception as exc:
        pytest.skip(f"embedded simulator unavailable: {exc}")
    try:
        assert handle.connection_string.startswith("tcp:")
        with connect(handle.connection_string, timeout_s=5) as link:
            assert link.autopilot == "ardupilot"
            res = upload(link, make_mission(12))
            assert res.verified
            assert len(download(link).items) == 13
    finally:
        handle.stop()


def test_tcp_refused_is_connection_failed():
    import socket

    from loiterpath.link import ConnectionFailed, connect

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with pytest.raises(ConnectionFailed, match="cannot open"):
        connect(f"tcp:127.0.0.1:{port}", timeout_s=1.0)


def test_fly_hands_over_to_a_px4_peer(peer_factory):
    """PX4 (the protocol peer as PX4, holding in AUTO.LOITER): no home item, the mission set current at
    0 and the switch is the mode change to MISSION; the upload in HOLD changes nothing before it."""
    from loiterpath.fly import fly_to_sensor
    from loiterpath.link import connect
    from loiterpath.link.vehicle import px4_custom_mode

    peer = peer_factory(autopilot="px4", params={"FW_R_LIM": 50.0, "FW_AIRSPD_TRIM": 22.0},
                        mode=px4_custom_mode(4, 3), speed_ms=22.0, speedup=30.0, telemetry_hz=30.0)
    with connect(peer.connection_string, timeout_s=5) as link:
        res = fly_to_sensor(link, sensor_lat=HOME[0] + 0.008, sensor_lon=HOME[1] + 0.004, radius_m=150,
                            loiter_alt_m=100, direction="cw", until="capture", check=False, capture_timeout_s=5.0,
                            state_window_s=0.5)
    assert res.upload.verified and not res.plan.mission.has_home
    assert res.switch.via == "mode" and peer.mode == px4_custom_mode(4, 4)
    assert res.start_error is not None and res.start_error.distance_m <= 15.0
