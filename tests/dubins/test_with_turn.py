"""The shortest path to a circle for an aircraft already turning (no start reversal), against an
independent brute force restricted to the same words (reference.c2c_words, dense arrival grid)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath.dubins import shortest_path_to_circle, shortest_path_with_turn
from loiterpath.dubins.with_turn import REVERSAL_STRAIGHT_RHO
from reference import _golden, c2c_words

TAU = 2.0 * math.pi


def _brute_with_turn(start, center, r, rho, direction, first, grid=1440):
    """(length, straight, word) of the shortest {first}S{L,R} path (zero-length arcs allowed: the
    first arc, S-first, single arcs; a reversal keeps its minimum straight), over a dense arrival
    grid refined by golden sections."""
    sd = 0.5 * math.pi if direction == "ccw" else -0.5 * math.pi
    seen = {}

    def f(phi):
        goal = (center[0] + r * math.cos(phi), center[1] + r * math.sin(phi), phi + sd)
        best = min(((sum(l), l[1], w) for w, l in c2c_words(start, goal, rho) if w[0] == first and w[1] == "S"
                    and (w[2] == first or l[1] >= REVERSAL_STRAIGHT_RHO * rho)),
                   default=(math.inf, 0.0, ""))
        seen[best[0]] = best
        return best[0]

    step = TAU / grid
    vals = [f(i * step) for i in range(grid)]
    best = min(vals)
    for i in range(grid):
        if vals[i] <= vals[i - 1] and vals[i] <= vals[(i + 1) % grid] and math.isfinite(vals[i]):
            best = _golden(f, (i - 1) * step, (i + 1) * step, best)
    return seen.get(best, (best, 0.0, ""))


coord = st.floats(-600.0, 600.0)
heading = st.floats(-math.pi, math.pi)


@settings(max_examples=60, deadline=None)
@given(coord, coord, heading, st.floats(60.0, 400.0), st.floats(20.0, 120.0),
       st.sampled_from(["cw", "ccw"]), st.sampled_from(["cw", "ccw"]))
def test_matches_the_restricted_brute_force(x, y, th, r, rho, direction, turn):
    if rho > r:
        rho, r = r, rho  # the circle at least as wide as the turn, as the planner requires
    start, center = (x, y, th), (0.0, 0.0)
    path = shortest_path_with_turn(start, center, r, rho, direction, turn)
    turn_side = "R" if turn == "cw" else "L"
    ref, straight, word = _brute_with_turn(start, center, r, rho, direction, "R" if turn == "cw" else "L")
    assert path.direction == direction
    against = "L" if turn == "cw" else "R"
    assert not path.word.startswith(against)
    assert path.length == pytest.approx(ref, rel=1e-6, abs=1e-4)
    # it is never shorter than the unrestricted optimum, and equals it when that keeps the turn
    free = shortest_path_to_circle(start, center, r, rho, direction)
    assert path.length >= free.length - 1e-6
    w, lens = free.word, [sg.length for sg in free.segments]
    kept = w[:1] in (turn_side, "S") and "LR" not in w and "RL" not in w
    if len(w) == 3 and w[0] != w[2]:
        kept = kept and lens[1] >= REVERSAL_STRAIGHT_RHO * rho
    if len(w) == 2 and w[0] == "S" and w[1] != turn_side:
        kept = kept and lens[0] >= REVERSAL_STRAIGHT_RHO * rho
    if kept:
        assert path.length == pytest.approx(free.length, abs=1e-4)  # 0.1 mm: tangent cases are not Lipschitz
    x1, y1, th1 = path.end
    assert math.hypot(x1, y1) == pytest.approx(r, abs=1e-6)


def test_a_start_that_would_reverse_turns_with_the_aircraft():
    # turning right (cw) inside a 250 m circle to be flown ccw: the free optimum turns left at once
    start = (40.0, 80.0, 0.0)  # heading east
    free = shortest_path_to_circle(start, (0.0, 0.0), 250.0, 53.0, "ccw")
    kept = shortest_path_with_turn(start, (0.0, 0.0), 250.0, 53.0, "ccw", "cw")
    assert free.word[0] == "L"
    assert kept.word[0] in "RS" and kept.length > free.length


def test_bad_turn_is_named():
    with pytest.raises(ValueError, match="turn must be"):
        shortest_path_with_turn((0.0, 0.0, 0.0), (0.0, 0.0), 100.0, 50.0, "cw", "right")
    with pytest.raises(ValueError, match="radius"):
        shortest_path_with_turn((0.0, 0.0, 0.0), (0.0, 0.0), -1.0, 50.0, "cw", "cw")

