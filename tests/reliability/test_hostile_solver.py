"""Hostile input for the Dubins solver: extreme scales (1e-3 .. 1e6 m) and near-degenerate geometry.

Properties (hypothesis, bounded examples, no deadline): every call either raises a ValueError naming an
argument or returns a finite path that ends on the target circle (within a tolerance relative to the
problem's largest magnitude), tangent to it in the direction it reports; the batch solver agrees
with the scalar one; ``shortest_path`` ends at the goal pose.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from loiterpath.dubins import shortest_path, shortest_path_to_circle, shortest_paths_to_circle

SETTINGS = settings(max_examples=300, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
EPS = 1e-12
QUARTERS = [k * math.pi / 2 for k in range(-4, 5)]

scale = st.floats(-3.0, 6.0).map(lambda e: 10.0 ** e)
heading = st.one_of(
    st.sampled_from(QUARTERS).flatmap(lambda q: st.sampled_from([q, q + EPS, q - EPS, q + 1e-9])),
    st.floats(-10.0, 10.0, allow_nan=False),
)
direction = st.sampled_from(["cw", "ccw", "either"])


@st.composite
def circle_problem(draw):
    """(start, center, r, rho): independent scales plus the degenerate cases of the brief."""
    r = draw(scale)
    rho_kind = draw(st.sampled_from(["free", "equal", "half", "half-", "half+", "equal+"]))
    rho = {"free": draw(scale), "equal": r, "half": r / 2, "half-": r / 2 * (1 - 1e-9),
           "half+": r / 2 * (1 + 1e-9), "equal+": r * (1 + 1e-12)}[rho_kind]
    cx, cy = draw(st.sampled_from([(0.0, 0.0), (1e6, -1e6), (-3.7e5, 2.2e3)]))
    where = draw(st.sampled_from(["on", "centre", "near-centre", "inside", "outside", "far", "on+eps"]))
    a = draw(st.floats(0.0, 2 * math.pi)) if draw(st.booleans()) else draw(st.sampled_from(QUARTERS))
    d = {"on": r, "centre": 0.0, "near-centre": r * 1e-12, "inside": r * draw(st.floats(0.0, 1.0)),
         "outside": r * (1 + draw(st.floats(0.0, 10.0))), "far": draw(scale) * 10.0,
         "on+eps": r * (1 + 1e-12)}[where]
    start = (cx + d * math.cos(a), cy + d * math.sin(a), draw(heading))
    return start, (cx, cy), r, rho


def _span(start, center, r) -> float:
    """Largest magnitude of the problem: coordinates and distance to the circle."""
    return max(abs(start[0]), abs(start[1]), abs(center[0]), abs(center[1]),
               math.hypot(start[0] - center[0], start[1] - center[1]) + r)


def _within_1e6_turn_radii(start, center, r, rho) -> None:
    """The properties are asserted while every coordinate is within 1e6 radii (circle and turn) of
    the origin; beyond that, the far-start regression tests below and in tests/dubins/test_circle.py (1e6-1e13 radii)."""
    assume(_span(start, center, r) <= 1e6 * min(r, rho))


@st.composite
def far_near_axis_problem(draw):
    """A start far away (1e3 .. 1e6 radii) with a heading within 1e-12 .. 1e-9 of an axis, tiny scale."""
    s = draw(st.floats(-3.0, 0.0).map(lambda e: 10.0 ** e))
    r, rho = s * draw(st.floats(1.0, 10.0)), s * draw(st.floats(1.0, 10.0))
    x = -min(r, rho) * draw(st.floats(3.0, 5.9).map(lambda e: 10.0 ** e))
    y = draw(st.sampled_from([0.0, 1e-3, -1e-3, 1.0, -1.0, 100.0])) * s
    th = draw(st.sampled_from(QUARTERS)) + draw(st.sampled_from([0.0, EPS, -EPS, 1e-9, -1e-9]))
    return (x, y, th), (0.0, 0.0), r, rho


@SETTINGS
@given(far_near_axis_problem(), direction)
def test_far_start_near_axis_heading_ends_on_the_circle(problem, want):
    start, center, r, rho = problem
    path = _solve_or_value_error(shortest_path_to_circle, start, center, r, rho, want)
    assert path is not None
    _assert_on_circle(path, center, r, _tol(start, center, r, rho), want)


def test_very_far_start_does_not_crash():
    shortest_path_to_circle((-399327.6004039324, 1.9098709664082902, 1e-12), (0.0, 0.0),
                            0.0010609473070529996, 0.001461206007365891, "cw")


def test_large_coordinates_small_circle_does_not_crash():
    off = 1e6
    path = shortest_path_to_circle((off - 281.23798257671297, off + 0.0007236935198307037, 0.0), (off, off),
                                   1e-3, 1e-3, "cw")
    x, y, _ = path.end
    assert abs(math.hypot(x - off, y - off) - 1e-3) <= 1e-6


def test_very_far_start_ends_on_the_circle():
    start, r = (-51499.51120722847, -0.056873681814488396, -1e-12), 0.0035567293297894815
    path = shortest_path_to_circle(start, (0.0, 0.0), r, 0.001289973081357366, "ccw")
    x, y, _ = path.end
    assert abs(math.hypot(x, y) - r) <= 1e-3 * r


def _tol(start, center, r, rho) -> float:
    return 1e-9 * max(abs(start[0]), abs(start[1]), abs(center[0]), abs(center[1]), r, rho, 1.0)


def _assert_on_circle(path, center, r, tol, want: str):
    assert math.isfinite(path.length) and path.length >= 0.0
    assert all(math.isfinite(s.length) and s.length >= 0.0 for s in path.segments)
    x, y, th = path.end
    assert all(math.isfinite(v) for v in (x, y, th))
    px, py = x - center[0], y - center[1]
    dist = math.hypot(px, py)
    assert abs(dist - r) <= tol * 10, f"ends {dist - r:+.3e} m off the circle (tol {tol:.1e})"
    assert path.direction in ("cw", "ccw")
    if want != "either":
        assert path.direction == want
    # tangent: heading perpendicular to the radius, turning the reported way
    sig = 1.0 if path.direction == "ccw" else -1.0
    if dist > 0:
        ex = math.cos(th) + sig * py / dist
        ey = math.sin(th) - sig * px / dist
        ang_tol = max(1e-6, 10 * tol / r)
        assert math.hypot(ex, ey) <= ang_tol, f"not tangent ({math.hypot(ex, ey):.2e} rad)"


def _solve_or_value_error(fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except ValueError as exc:
        text = str(exc)
        assert any(n in text for n in ("start", "center", "radius", "turn_radius", "direction", "radii",
                                       "starts", "centers", "turn_radii", "goal")), text
        return None


@SETTINGS
@given(circle_problem(), direction)
@example(((0.0, 0.0, 0.0), (0.0, 0.0), 1.0, 1.0), "either")              # start at the centre, rho == r
@example(((1.0, 0.0, math.pi / 2), (0.0, 0.0), 1.0, 0.5), "ccw")          # on the circle, tangent
@example(((1.0, 0.0, math.pi / 2 + EPS), (0.0, 0.0), 1.0, 0.5), "cw")     # tangent the wrong way
@example(((1e6, 0.0, -math.pi / 2 - EPS), (0.0, 0.0), 1e6, 5e5), "either")
@example(((1e-3, 0.0, math.pi), (0.0, 0.0), 1e-3, 1e-3), "ccw")
@example(((0.0, 0.0, 0.0), (0.0, 0.0), 1e-3, 1e6), "cw")
def test_shortest_path_to_circle_ends_on_the_circle(problem, want):
    start, center, r, rho = problem
    _within_1e6_turn_radii(start, center, r, rho)
    path = _solve_or_value_error(shortest_path_to_circle, start, center, r, rho, want)
    assert path is not None, "valid finite input must not raise"
    _assert_on_circle(path, center, r, _tol(start, center, r, rho), want)


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(circle_problem(), min_size=1, max_size=12), direction)
def test_batch_agrees_with_scalar(problems, want):
    starts = np.array([p[0] for p in problems])
    centers = np.array([p[1] for p in problems])
    radii = np.array([p[2] for p in problems])
    rhos = np.array([p[3] for p in problems])
    batch = shortest_paths_to_circle(starts, centers, radii, rhos, want)
    assert np.all(np.isfinite(batch.length))
    for i, (start, center, r, rho) in enumerate(problems):
        if _span(start, center, r) > 1e6 * min(r, rho):
            continue
        one = shortest_path_to_circle(start, center, r, rho, want)
        tol = _tol(start, center, r, rho)
        _assert_on_circle(batch.path(i), center, r, tol, want)
        assert abs(batch.length[i] - one.length) <= 1e-6 * max(1.0, one.length) + 10 * tol


pose = st.tuples(scale.flatmap(lambda s: st.floats(-s, s)), scale.flatmap(lambda s: st.floats(-s, s)), heading)


@SETTINGS
@given(pose, pose, scale)
@example((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0)
@example((0.0, 0.0, 0.0), (0.0, 0.0, math.pi), 1e-3)
@example((0.0, 0.0, math.pi / 2), (1e-3, 0.0, math.pi / 2 + EPS), 1e6)
@example((1e6, 1e6, 0.0), (-1e6, -1e6, -EPS), 1e-3)
def test_shortest_path_ends_at_the_goal(start, goal, rho):
    # distances up to 1e6 turn radii (farther starts: the regression tests below)
    assume(max(abs(start[0]), abs(start[1]), abs(goal[0]), abs(goal[1])) <= 1e6 * rho)
    path = _solve_or_value_error(shortest_path, start, goal, rho)
    assert path is not None
    assert math.isfinite(path.length)
    x, y, th = path.end
    mag = max(abs(start[0]), abs(start[1]), abs(goal[0]), abs(goal[1]), rho, 1.0)
    assert math.hypot(x - goal[0], y - goal[1]) <= 1e-8 * mag
    dth = (th - goal[2] + math.pi) % (2 * math.pi) - math.pi
    assert abs(dth) <= max(1e-7, 1e-8 * mag / rho)


def test_shortest_path_far_goal_small_turn_radius():
    goal = (0.0, 0.0, -math.pi / 2)
    path = shortest_path((-167773.0, 0.0, 0.0), goal, 0.01)
    x, y, _ = path.end
    assert math.hypot(x - goal[0], y - goal[1]) <= 1e-6


NAN, INF = float("nan"), float("inf")
BAD = [
    ("start", (NAN, 0.0, 0.0)), ("start", (0.0, INF, 0.0)), ("start", (0.0, 0.0, -INF)), ("start", (1.0, 2.0)),
    ("start", "abc"), ("start", None), ("center", (NAN, 0.0)), ("center", (0.0, INF)), ("center", (1.0,)),
    ("center", None), ("radius", NAN), ("radius", INF), ("radius", -1.0), ("radius", 0.0), ("radius", "x"),
    ("radius", None), ("turn_radius", NAN), ("turn_radius", INF), ("turn_radius", -1e-3), ("turn_radius", 0.0),
    ("turn_radius", [1.0, 2.0]), ("direction", "sideways"), ("direction", None), ("direction", 1),
]


@pytest.mark.parametrize("arg,bad", BAD, ids=[f"{a}={b!r}" for a, b in BAD])
def test_bad_arguments_raise_value_error_naming_them(arg, bad):
    kw = dict(start=(10.0, 0.0, 0.0), center=(0.0, 0.0), radius=5.0, turn_radius=2.0, direction="either")
    kw[arg] = bad
    with pytest.raises(ValueError) as ei:
        shortest_path_to_circle(**kw)
    assert arg in str(ei.value)
    if arg != "direction":
        batch_kw = dict(starts=[kw["start"]] if arg == "start" else [(10.0, 0.0, 0.0)],
                        centers=kw["center"], radii=kw["radius"], turn_radii=kw["turn_radius"])
        with pytest.raises(ValueError):
            shortest_paths_to_circle(**batch_kw)
    if arg in ("start", "turn_radius"):
        with pytest.raises(ValueError) as ei:
            shortest_path(kw["start"], (0.0, 0.0, 0.0), kw["turn_radius"])
        assert arg in str(ei.value)
