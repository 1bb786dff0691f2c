"""Metrics and verdicts on synthetic tracks whose errors are known exactly."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _check_support import RHO, R, sls_path
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath.check import Thresholds, Track, check_track
from loiterpath.check.geometry import distance_to_path
from loiterpath.check.synthetic import ideal_track, plan_for_path
from loiterpath.dubins.path import DubinsPath, Segment
from loiterpath.errors import InputError



def test_perfect_track_passes_with_zero_error(plan_ccw):
    rep = check_track(plan_ccw, ideal_track(plan_ccw))
    tr, lo = rep.metrics.transit, rep.metrics.loiter
    assert rep.passed and rep.failed == ()
    assert tr.xtrack_max_m < 1e-6
    assert lo.captured and lo.direction == "ccw"
    # captured on the last straight once within 8 m of the circle and 20 deg of the tangent:
    # |y| < R tan(20 deg) = 36.4 m before the path end
    exp = plan_ccw.expected_time_s
    assert exp - 36.4 / 22.0 - 0.15 <= lo.capture_time_s <= exp - 36.4 / 22.0 + 0.15
    # the plan's own flight meets the same rule at the same time: the arrival ratio is 1
    assert lo.expected_time_s == exp
    assert lo.planned_capture_time_s == pytest.approx(exp - 36.4 / 22.0, abs=0.15)
    assert lo.time_ratio == pytest.approx(1.0, abs=0.02)
    assert lo.radius_mean_m == pytest.approx(R, abs=0.3)
    assert lo.turns_completed == pytest.approx(2.0 + 36.4 / (2 * math.pi * R), abs=0.01)
    assert lo.alt_error_rms_m == 0.0
    assert rep.metrics.quality.problems == ()


@pytest.mark.parametrize("offset", [3.0, -7.5, 20.0])
def test_offset_track_error_is_the_offset(plan_ccw, offset):
    rep = check_track(plan_ccw, ideal_track(plan_ccw, offset_m=offset))
    tr = rep.metrics.transit
    assert tr.xtrack_mean_m == pytest.approx(abs(offset), abs=1e-6)
    assert tr.xtrack_rms_m == pytest.approx(abs(offset), abs=1e-6)
    assert tr.xtrack_p95_m == pytest.approx(abs(offset), abs=1e-6)
    assert tr.xtrack_max_m == pytest.approx(abs(offset), abs=1e-6)
    assert rep.verdict("transit_rms").passed == (abs(offset) <= 10.0)


def test_offset_beyond_threshold_fails_transit(plan_ccw):
    # default RMS limit max(10, 0.2 * 50) = 10 m, max limit max(25, 0.5 * 50) = 25 m
    rep = check_track(plan_ccw, ideal_track(plan_ccw, offset_m=-12.0))
    assert rep.verdict("transit_rms").status == "fail"
    assert rep.verdict("transit_max").passed
    assert not rep.passed and "transit_rms" in rep.failed
    # and an override lets it pass
    rep2 = check_track(plan_ccw, ideal_track(plan_ccw, offset_m=-12.0), Thresholds(transit_rms_m=12.5))
    assert rep2.passed


def test_worst_point_is_located(plan_ccw):
    tr0 = ideal_track(plan_ccw)
    x, y = tr0.to_local(__import__("loiterpath.geo", fromlist=["LocalFrame"]).LocalFrame(
        plan_ccw.origin_lat, plan_ccw.origin_lon))
    # push one sample on the first straight 30 m north of the path
    i = 50
    from loiterpath.geo import LocalFrame
    fr = LocalFrame(plan_ccw.origin_lat, plan_ccw.origin_lon)
    lat, lon = fr.to_geodetic(x[i], y[i] + 30.0)
    la, lo = tr0.lat.copy(), tr0.lon.copy()
    la[i], lo[i] = lat, lon
    tr = Track(tr0.t_s, la, lo, tr0.alt_m, tr0.heading_deg, tr0.groundspeed_ms, source="spike")
    m = check_track(plan_ccw, tr).metrics.transit
    assert m.xtrack_max_m == pytest.approx(30.0, abs=1e-6)
    assert m.worst_t_s == pytest.approx(tr0.t_s[i])
    assert (m.worst_lat, m.worst_lon) == pytest.approx((lat, lon))
    assert m.worst_x_m == pytest.approx(x[i], abs=1e-6)


def test_wrong_way_circle_is_caught(plan_ccw):
    rep = check_track(plan_ccw, ideal_track(plan_ccw, loiter_direction="cw"))
    lo = rep.metrics.loiter
    assert lo.reached_circle and not lo.captured
    assert lo.direction == "cw"
    assert lo.turns_completed == pytest.approx(-2.0, abs=0.1)
    assert lo.angular_rate_deg_s < 0
    assert rep.verdict("direction").status == "fail"
    assert rep.verdict("loiter_reached").status == "fail"
    assert rep.verdict("loiter_radius").status == "not measured"
    assert not rep.passed
    assert any("never captures" in p for p in rep.metrics.quality.problems)


def test_cw_plan_flown_cw_passes(plan_cw):
    rep = check_track(plan_cw, ideal_track(plan_cw, loiter_turns=1.5))
    assert rep.passed
    assert rep.metrics.loiter.direction == "cw"
    assert rep.metrics.loiter.angular_rate_deg_s == pytest.approx(-math.degrees(22.0 / R), rel=0.05)


def test_track_that_never_reaches_the_loiter(plan_ccw):
    full = ideal_track(plan_ccw)
    # keep only the first 30 s (the first straight and the turn): never near the circle
    tr = full.slice_time(0.0, 30.0)
    rep = check_track(plan_ccw, tr)
    lo = rep.metrics.loiter
    assert not lo.reached_circle and not lo.captured and lo.direction is None
    assert rep.verdict("loiter_reached").status == "fail"
    assert rep.verdict("direction").status == "not measured"
    assert not rep.passed
    assert any("never reaches the loiter" in p for p in rep.metrics.quality.problems)
    # the transit is still measured: all of the track, on the path
    assert rep.metrics.transit.n_points == len(tr)
    assert rep.metrics.transit.xtrack_max_m < 1e-6
    assert rep.metrics.transit.progress_fraction == pytest.approx(30.0 * 22.0 / plan_ccw.path.length, abs=0.01)


def test_loiter_radius_error_and_spread(plan_ccw):
    rep = check_track(plan_ccw, ideal_track(plan_ccw, loiter_radius_m=R + 5.0, loiter_turns=4))
    lo = rep.metrics.loiter
    assert lo.radius_error_m == pytest.approx(5.0, abs=0.3)
    assert rep.verdict("loiter_radius").passed  # limit max(2, 0.08 R) = 8 m
    rep2 = check_track(plan_ccw, ideal_track(plan_ccw, loiter_radius_m=R + 5.0), Thresholds(radius_error_max_m=4.0))
    assert rep2.verdict("loiter_radius").status == "fail"


def test_noisy_track_with_known_sigma(plan_ccw):
    sigma = 2.0
    rep = check_track(plan_ccw, ideal_track(plan_ccw, noise_sigma_m=sigma, loiter_turns=6, with_heading=False, seed=7))
    tr, lo = rep.metrics.transit, rep.metrics.loiter
    # distance to a line of isotropic 2-D noise of per-axis sigma: |N(0, sigma)|
    assert tr.xtrack_rms_m == pytest.approx(sigma, rel=0.1)
    assert tr.xtrack_mean_m == pytest.approx(sigma * math.sqrt(2 / math.pi), rel=0.1)
    assert lo.captured and lo.direction == "ccw"
    assert lo.radius_std_m == pytest.approx(sigma, rel=0.15)
    assert lo.radius_mean_m == pytest.approx(R, abs=0.5)
    assert rep.passed


def test_altitude_error(plan_ccw):
    rep = check_track(plan_ccw, ideal_track(plan_ccw, alt_offset_m=-12.0))
    lo, tr = rep.metrics.loiter, rep.metrics.transit
    assert lo.alt_error_mean_m == pytest.approx(-12.0)
    assert lo.alt_error_rms_m == pytest.approx(12.0)
    assert tr.alt_error_rms_m == pytest.approx(12.0)
    assert rep.verdict("altitude").status == "fail"


def test_gaps_duplicates_out_of_order_are_reported(plan_ccw):
    base = ideal_track(plan_ccw, loiter_turns=3)
    t = base.t_s.copy()
    idx = np.arange(t.size)
    gap = (t > 70.0) & (t < 80.0)  # a 10 s hole in the loiter
    keep = idx[~gap]
    dups = keep[100:105]  # five samples recorded twice
    order = np.concatenate([keep, dups])
    order = order[np.argsort(t[order], kind="stable")]
    order[[20, 21]] = order[[21, 20]]  # one pair swapped
    pick = lambda a: a[order]  # noqa: E731
    tr = Track(pick(t), pick(base.lat), pick(base.lon), pick(base.alt_m), pick(base.heading_deg),
               pick(base.groundspeed_ms), source="messy")
    rep = check_track(plan_ccw, tr)
    q = rep.metrics.quality
    assert q.n_samples == order.size
    assert q.n_duplicates == 5
    assert q.n_out_of_order == 1
    assert q.n_gaps == 1
    assert q.max_gap_s == pytest.approx(10.1, abs=0.11)
    assert q.gaps[0][0] == pytest.approx(70.0, abs=0.11)
    assert rep.verdict("data_gaps").status == "fail"  # limit max(3, 2 * 50 / 22) = 4.5 s
    assert len(q.problems) == 3
    # the flight itself is measured as if clean
    assert rep.metrics.transit.xtrack_max_m < 1e-6
    assert rep.metrics.loiter.captured


def test_non_finite_samples_are_dropped_and_counted(plan_ccw):
    base = ideal_track(plan_ccw)
    lat = base.lat.copy()
    lat[[10, 11, 12]] = np.nan
    tr = Track(base.t_s, lat, base.lon, base.alt_m, source="holes")
    rep = check_track(plan_ccw, tr)
    assert rep.metrics.quality.n_nonfinite == 3
    assert rep.metrics.quality.n_used == len(base) - 3


def test_too_short_track_is_bad_input(plan_ccw):
    base = ideal_track(plan_ccw)
    with pytest.raises(InputError, match="usable sample"):
        check_track(plan_ccw, Track(base.t_s[:1], base.lat[:1], base.lon[:1], base.alt_m[:1], source="one"))


def test_start_is_found_after_a_lead_in(plan_ccw):
    base = ideal_track(plan_ccw, t0_s=100.0)
    from loiterpath.geo import LocalFrame
    fr = LocalFrame(plan_ccw.origin_lat, plan_ccw.origin_lon)
    # 60 s flying east towards the start from 1320 m west of it
    tl = np.arange(0.0, 60.0, 0.1) + 40.0
    sx, sy, _ = plan_ccw.path.start
    xl = sx - 22.0 * (100.0 - tl)
    la, lo = fr.to_geodetic(xl, np.full(tl.size, sy))
    tr = Track(np.concatenate([tl, base.t_s]), np.concatenate([la, base.lat]), np.concatenate([lo, base.lon]),
               np.concatenate([np.full(tl.size, 100.0), base.alt_m]), source="lead-in")
    rep = check_track(plan_ccw, tr)
    q = rep.metrics.quality
    assert q.start_t_s == pytest.approx(100.0, abs=0.11)
    assert "closest approach" in q.start_method
    assert rep.metrics.loiter.capture_time_s == pytest.approx(
        check_track(plan_ccw, base).metrics.loiter.capture_time_s, abs=0.2)
    # a given start overrides
    rep2 = check_track(plan_ccw, tr, start_time_s=100.0)
    assert rep2.metrics.quality.start_method == "given"


def test_slow_capture_fails_capture_time(plan_ccw):
    rep = check_track(plan_ccw, ideal_track(plan_ccw), Thresholds(capture_time_max_s=10.0))
    assert rep.verdict("capture_time").status == "fail"


def test_thresholds_scale_with_the_plan():
    small = plan_for_path(sls_path(), 100.0, "ccw")
    big_path = DubinsPath((0.0, -3000.0, math.pi / 2), (Segment("S", 2500.0),), 200.0, "ccw")
    big = plan_for_path(big_path, 500.0, "ccw", groundspeed_ms=25.0)
    a, b = Thresholds().resolve(small), Thresholds().resolve(big)
    assert a.transit_rms_m == 10.0 and b.transit_rms_m == pytest.approx(40.0)
    assert a.transit_max_m == 25.0 and b.transit_max_m == pytest.approx(100.0)
    assert a.capture_band_m == pytest.approx(8.0) and b.capture_band_m == pytest.approx(40.0)
    assert b.radius_spread_max_m == pytest.approx(25.0)
    assert b.max_gap_s == pytest.approx(16.0)
    assert Thresholds(transit_rms_m=3).resolve(big).transit_rms_m == 3.0
    with pytest.raises(InputError):
        Thresholds(transit_rms_m=-1)


def test_report_json_and_text(plan_ccw, tmp_path):
    rep = check_track(plan_ccw, ideal_track(plan_ccw, loiter_direction="cw"))
    d = json.loads(rep.to_json())
    assert d["format"] == "loiterpath-check-report" and d["passed"] is False
    assert set(d["failed"]) == {"loiter_reached", "direction"}
    assert d["metrics"]["loiter"]["capture_time_s"] is None
    p = rep.save(tmp_path / "r.json")
    assert json.loads(p.read_text()) == d
    text = rep.summary_text()
    assert "FAILED" in text and "direction" in text and "flew cw" in text


def test_progress_callback(plan_ccw):
    calls = []
    check_track(plan_ccw, ideal_track(plan_ccw), progress=lambda d, t, w: calls.append((d, t, w)))
    assert calls[-1][0] == calls[-1][1]


# --- exact distance to the path, against dense sampling -------------------------------------------

paths = st.builds(
    lambda x, y, th, kinds, lens, rho: DubinsPath((x, y, th), tuple(Segment(k, l) for k, l in zip(kinds, lens)), rho),
    st.floats(-500, 500), st.floats(-500, 500), st.floats(0, 2 * math.pi),
    st.lists(st.sampled_from("LRS"), min_size=1, max_size=3),
    st.lists(st.floats(1.0, 300.0), min_size=3, max_size=3), st.floats(20.0, 150.0),
)


@settings(max_examples=60, deadline=None)
@given(paths, st.lists(st.tuples(st.floats(-900, 900), st.floats(-900, 900)), min_size=1, max_size=20))
def test_distance_to_path_matches_dense_sampling(path, pts):
    p = np.asarray(pts)
    d, s = distance_to_path(path, p[:, 0], p[:, 1])
    dense = path.sample(0.05)
    brute = np.min(np.hypot(p[:, 0, None] - dense[None, :, 0], p[:, 1, None] - dense[None, :, 1]), axis=1)
    # the exact distance is never above the sampled one, and within the sampling step of it
    assert np.all(d <= brute + 1e-6)
    assert np.all(d >= brute - 0.05)
    # the reported arc length is where that distance is attained
    q = path.pose_at(s)
    assert np.allclose(np.hypot(p[:, 0] - q[:, 0], p[:, 1] - q[:, 1]), d, atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.9 * RHO, 0.9 * RHO), st.sampled_from(["ccw", "cw"]))
def test_any_offset_below_turn_radius_is_measured_exactly(offset, direction):
    plan = plan_for_path(sls_path(direction), R, direction)
    tr = check_track(plan, ideal_track(plan, offset_m=offset, dt_s=0.5, loiter_turns=1.2)).metrics.transit
    assert tr.xtrack_max_m == pytest.approx(abs(offset), abs=1e-6)
    assert tr.xtrack_rms_m == pytest.approx(abs(offset), abs=1e-6)


def test_leaving_the_circle_ends_the_loiter(plan_ccw):
    """After two turns the aircraft flies away (as in RTL): the loiter statistics stop there."""
    from loiterpath.geo import LocalFrame

    base = ideal_track(plan_ccw, loiter_turns=2.0)
    fr = LocalFrame(plan_ccw.origin_lat, plan_ccw.origin_lon)
    x, y = base.to_local(fr)
    t_away = base.t_s[-1] + 0.1 * np.arange(1, 601)
    xa = x[-1] + 22.0 * 0.1 * np.arange(1, 601)  # east, away from the circle
    la, lo = fr.to_geodetic(xa, np.full(xa.size, y[-1]))
    tr = Track(np.concatenate([base.t_s, t_away]), np.concatenate([base.lat, la]), np.concatenate([base.lon, lo]),
               np.full(base.t_s.size + 600, 100.0), source="rtl")
    rep = check_track(plan_ccw, tr)
    lo_m = rep.metrics.loiter
    assert lo_m.left_t_s is not None and lo_m.left_t_s > base.t_s[-1]
    assert lo_m.radius_max_m < R + 0.5 * R + 1e-6
    assert lo_m.turns_completed == pytest.approx(2.0 + 36.4 / (2 * math.pi * R), abs=0.05)
    assert rep.passed
    assert (rep.metrics.series.phase[-100:] == 3).all()
