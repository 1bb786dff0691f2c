"""Legs between loiters against a brute force over departure and arrival angles (the reference's
own config-to-config solver, tests/dubins/reference.py), and the issue's example."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath.dubins.path import advance
from loiterpath.tour.circle_poses import tangent_poses
from loiterpath.tour.legs import free_departure_legs, legs_after_arrival
from reference import PHI, brute_force_to_circle

TAU = 2.0 * math.pi
NAME = {1.0: "ccw", -1.0: "cw"}


def _golden_min(f, a, b, best, tol=1e-10):
    c, d = b - PHI * (b - a), a + PHI * (b - a)
    fc, fd = f(c), f(d)
    best = min(best, fc, fd)
    while b - a > tol:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - PHI * (b - a)
            fc = f(c)
            best = min(best, fc)
        else:
            a, c, fc = c, d, fd
            d = a + PHI * (b - a)
            fd = f(d)
            best = min(best, fd)
    return best


def brute_departure(f, lo, hi, grid=90, periodic=True):
    """min of f over [lo, hi]: a grid, golden section on its three best local minima."""
    step = (hi - lo) / grid
    xs = [lo + i * step for i in range(grid + (0 if periodic else 1))]
    vals = [f(x) for x in xs]
    m = len(xs)
    mins = [i for i in range(m) if (periodic or 0 < i) and vals[i] <= vals[i - 1]
            and (vals[i] <= vals[(i + 1) % m] if periodic or i + 1 < m else True)]
    if not periodic:
        mins.append(0)
    best = min(vals)
    for i in sorted(mins, key=lambda i: vals[i])[:3]:
        a, b = xs[i] - step, xs[i] + step
        if not periodic:
            a, b = max(a, lo), min(b, hi)
        best = _golden_min(f, a, b, best)
    return best


def _leg_ref(fx, fy, fr, fs, tx, ty, tr, ts, rho):
    def g(phi):
        pose = tuple(float(v) for v in tangent_poses(fx, fy, fr, phi, fs))
        return brute_force_to_circle(pose, (tx, ty), tr, rho, NAME[ts], grid=180)
    return g


def test_issue_example_leave_at_once_vs_common_tangent():
    # 150 m loiter (ccw, centre (0, 150)) reached at (0, 0) heading east; the next 150 m loiter 1 km
    # behind; 50 m turns
    legs = legs_after_arrival(-math.pi / 2, 0.0, 150.0, 150.0, 1.0, -1000.0, 150.0, 150.0, 1.0, 50.0)
    assert round(float(legs.length[0])) == 1031
    assert float(legs.departure[0]) == 1.5 * math.pi  # leaving at once
    # flying on half a turn to the tangent point and along the common tangent: 1,471 m, and it
    # does reach the next circle tangentially, circulating ccw
    pose = advance((0.0, 0.0, 0.0), "L", 150.0 * math.pi, 150.0)
    end = advance(pose, "S", 1000.0, 50.0)
    assert math.hypot(end[0] + 1000.0, end[1] - 150.0) == pytest_approx(150.0)
    assert round(150.0 * math.pi + 1000.0) == 1471


def pytest_approx(v):
    import pytest
    return pytest.approx(v, abs=1e-6)


coords = st.floats(-1500.0, 1500.0)
radii = st.floats(60.0, 250.0)
sig = st.sampled_from([1.0, -1.0])


@settings(max_examples=6, deadline=None)
@given(coords, coords, radii, sig, coords, coords, radii, sig, st.floats(0.0, TAU), st.floats(20.0, 60.0))
def test_departure_after_arrival_equals_brute_force(fx, fy, fr, fs, tx, ty, tr, ts, alpha, rho):
    if math.hypot(tx - fx, ty - fy) < fr + tr + 1.0:
        tx += 3.0 * (fr + tr)  # separate circles (a tour's loiters do not overlap)
    legs = legs_after_arrival(alpha, fx, fy, fr, fs, tx, ty, tr, ts, rho)
    s = float(np.mod(fs * (legs.departure[0] - alpha), TAU))
    ours = fr * s + float(legs.length[0])
    g = _leg_ref(fx, fy, fr, fs, tx, ty, tr, ts, rho)
    ref = brute_departure(lambda sv: fr * sv + g(alpha + fs * sv), 0.0, TAU, grid=60, periodic=False)
    assert ours <= ref * (1 + 1e-9) + 1e-9
    assert ours >= ref * (1 - 1e-9) - 1e-9
    assert s == 0.0  # fr >= rho: leaving at once (docs/tour.md)


@settings(max_examples=6, deadline=None)
@given(coords, coords, radii, sig, coords, coords, radii, sig, st.floats(20.0, 60.0))
def test_free_departure_equals_brute_force(fx, fy, fr, fs, tx, ty, tr, ts, rho):
    if math.hypot(tx - fx, ty - fy) < fr + tr + 1.0:
        tx += 3.0 * (fr + tr)
    legs = free_departure_legs(fx, fy, fr, fs, tx, ty, tr, ts, rho)
    g = _leg_ref(fx, fy, fr, fs, tx, ty, tr, ts, rho)
    ref = brute_departure(g, 0.0, TAU, grid=90)
    ours = float(legs.length[0])
    assert ours == pytest_rel(ref)
    assert g(float(legs.departure[0])) == pytest_rel(ours)  # the departure found is that length


def pytest_rel(v):
    import pytest
    return pytest.approx(v, rel=1e-9, abs=1e-7)


@settings(max_examples=4, deadline=None)
@given(coords, coords, st.floats(25.0, 45.0), sig, coords, coords, radii, sig, st.floats(0.0, TAU))
def test_tight_loiter_departure_is_a_real_optimum(fx, fy, fr, fs, tx, ty, tr, ts, alpha):
    # a loiter tighter than the turn radius (rho = 50 m): flying on is not a path at rho, the
    # departure is a genuine 1-D optimum over the arc flown on
    rho = 50.0
    if math.hypot(tx - fx, ty - fy) < fr + tr + 1.0:
        tx += 3.0 * (fr + tr)
    legs = legs_after_arrival(alpha, fx, fy, fr, fs, tx, ty, tr, ts, rho)
    s = float(np.mod(fs * (legs.departure[0] - alpha), TAU))
    if s > TAU - 1e-9:
        s = 0.0
    ours = fr * s + float(legs.length[0])
    g = _leg_ref(fx, fy, fr, fs, tx, ty, tr, ts, rho)
    ref = brute_departure(lambda sv: fr * sv + g(alpha + fs * sv), 0.0, TAU, grid=60, periodic=False)
    assert ours == pytest_rel(ref)
