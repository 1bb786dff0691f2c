"""The analytic solver against an independent brute force, DBM(3600), geometry and invariances.

Every regime: turn radius above, equal to, below and below half the circle radius; start outside,
on and inside the circle; centres anywhere up to 1e5 m; seeded, so failures reproduce.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from loiterpath.dubins import shortest_path_to_circle, shortest_paths_to_circle
from loiterpath.dubins.dbm import dbm_lengths_to_circle
from reference import RATIO_REGIMES, START_REGIMES, brute_force_to_circle, integrate, random_suite

TAU = 2.0 * math.pi
N_PER_REGIME = 200
# Relative tolerance on lengths, measured against max(length, turn radius): a CC optimum sits where
# a straight shrinks to zero, and its length is not Lipschitz in the arrival point there (a 1e-12 m
# miss can be 1e-9 m shorter), so paths much shorter than rho are compared at the scale of rho.
REL = 1e-9
FAMILY = {"RLR", "LRL", "RSR", "RSL", "LSR", "LSL", "SR", "SL", "RL", "LR", "R", "L", ""}
REGIMES = [(a, b) for a in RATIO_REGIMES for b in START_REGIMES]


def scale_of(p) -> float:
    """Length scale (m) of a problem, for relative tolerances."""
    x0, y0, _ = p["start"]
    cx, cy = p["center"]
    return p["radius"] + p["turn_radius"] + math.hypot(x0 - cx, y0 - cy)


def arrival_errors(path, center, radius):
    """(|distance to centre - r|, heading error vs the tangent of path.direction) at the end."""
    x, y, th = path.end
    dx, dy = x - center[0], y - center[1]
    off = abs(math.hypot(dx, dy) - radius)
    tangent = math.atan2(dy, dx) + (math.pi / 2 if path.direction == "ccw" else -math.pi / 2)
    return off, abs(math.remainder(th - tangent, TAU))


def structural_problems(path, center, scale) -> list[str]:
    """Lemma checks: straights aim through the centre; CCC junctions collinear with it."""
    out = []
    cx, cy = center
    poses = path.junctions
    for seg, (x, y, th) in zip(path.segments, poses):
        if seg.kind == "S":
            miss = abs((cx - x) * math.sin(th) - (cy - y) * math.cos(th))
            if miss > 1e-8 * scale:
                out.append(f"straight misses the centre by {miss:.3e} m")
    if path.word in ("RLR", "LRL"):
        (x1, y1, _), (x2, y2, _) = poses[1], poses[2]
        chord = math.hypot(x2 - x1, y2 - y1)
        miss = abs((x1 - cx) * (y2 - cy) - (y1 - cy) * (x2 - cx)) / max(chord, 1e-300)
        if miss > 1e-8 * scale:
            out.append(f"CCC junction line misses the centre by {miss:.3e} m")
    return out


_CACHE: dict = {}


def solved_suite(ratio: str, where: str):
    """The regime's problems with brute-force lengths and DBM(3600) lengths (cached per process)."""
    key = (ratio, where)
    if key not in _CACHE:
        seed = 1000 * RATIO_REGIMES.index(ratio) + START_REGIMES.index(where) + 17
        suite = random_suite(ratio, where, N_PER_REGIME, seed)
        for p in suite:
            p["brute"] = brute_force_to_circle(p["start"], p["center"], p["radius"], p["turn_radius"], p["direction"])
        for direction in ("cw", "ccw", "either"):
            group = [p for p in suite if p["direction"] == direction]
            dbm = dbm_lengths_to_circle(
                np.array([p["start"] for p in group]),
                np.array([p["center"] for p in group]),
                np.array([p["radius"] for p in group]),
                np.array([p["turn_radius"] for p in group]),
                levels=3600,
                direction=direction,
            )
            for p, v in zip(group, dbm):
                p["dbm3600"] = float(v)
        _CACHE[key] = suite
    return _CACHE[key]


@pytest.mark.parametrize("ratio,where", REGIMES)
def test_randomised_suite(ratio, where):
    suite = solved_suite(ratio, where)
    failures = []
    for i, p in enumerate(suite):
        path = shortest_path_to_circle(p["start"], p["center"], p["radius"], p["turn_radius"], p["direction"])
        scale = scale_of(p)
        what = []
        b = p["brute"]
        if abs(path.length - b) > REL * max(b, p["turn_radius"]):
            what.append(f"length {path.length!r} != brute force {b!r} (rel {(path.length - b) / b:.2e})")
        if path.length > p["dbm3600"] * (1 + REL):
            what.append(f"length {path.length!r} > DBM(3600) {p['dbm3600']!r}")
        if p["direction"] != "either" and path.direction != p["direction"]:
            what.append(f"direction {path.direction!r} requested {p['direction']!r}")
        if path.direction not in ("cw", "ccw"):
            what.append(f"direction {path.direction!r}")
        else:
            off, dth = arrival_errors(path, p["center"], p["radius"])
            if off > REL * max(p["radius"], p["turn_radius"]):
                what.append(f"end is {off:.3e} m off the circle")
            if dth > 1e-9:
                what.append(f"end heading {dth:.3e} rad off the tangent")
        if path.word not in FAMILY:
            what.append(f"word {path.word!r} outside the 12 types")
        x0, y0, t0 = p["start"]
        if path.start[:2] != (x0, y0) or abs(math.remainder(path.start[2] - t0, TAU)) > 1e-12:
            what.append(f"start {path.start} != {p['start']}")
        ref_end = integrate(p["start"], [(s.kind, s.length) for s in path.segments], p["turn_radius"])
        if math.hypot(ref_end[0] - path.end[0], ref_end[1] - path.end[1]) > REL * scale:
            what.append("DubinsPath.end disagrees with an independent integration")
        what += structural_problems(path, p["center"], scale)
        if what:
            failures.append(f"case {i} {path.word} {p['direction']} start={p['start']} center={p['center']} "
                            f"r={p['radius']!r} rho={p['turn_radius']!r}: " + "; ".join(what))
    assert not failures, f"{len(failures)}/{len(suite)} cases fail:\n" + "\n".join(failures[:15])


@pytest.mark.parametrize("ratio,where", REGIMES)
def test_batch_equals_scalar(ratio, where):
    suite = random_suite(ratio, where, N_PER_REGIME, 99 + 7 * RATIO_REGIMES.index(ratio) + START_REGIMES.index(where))
    for direction in ("cw", "ccw", "either"):
        starts = np.array([p["start"] for p in suite])
        centers = np.array([p["center"] for p in suite])
        radii = np.array([p["radius"] for p in suite])
        rhos = np.array([p["turn_radius"] for p in suite])
        batch = shortest_paths_to_circle(starts, centers, radii, rhos, direction)
        assert batch.length.shape == (len(suite),)
        assert batch.segment_lengths.shape == (len(suite), 3)
        np.testing.assert_allclose(batch.segment_lengths.sum(axis=1), batch.length, rtol=1e-12, atol=0)
        for i, p in enumerate(suite):
            one = shortest_path_to_circle(p["start"], p["center"], p["radius"], p["turn_radius"], direction)
            assert batch.length[i] == pytest.approx(one.length, rel=REL, abs=REL * p["turn_radius"]), (i, p)
            bp = batch.path(i)
            assert bp.length == pytest.approx(one.length, rel=REL, abs=REL * p["turn_radius"])
            assert bp.direction == batch.direction[i]
            assert bp.word == batch.word[i]
            if direction != "either":
                assert batch.direction[i] == direction
            else:
                assert batch.direction[i] in ("cw", "ccw")


def test_batch_broadcasts_one_circle():
    starts = np.array([[100.0, 20.0, 0.3], [-50.0, 10.0, 2.0], [3.0, 4.0, -1.0]])
    batch = shortest_paths_to_circle(starts, (0.0, 0.0), 30.0, 12.0, "ccw")
    for i in range(3):
        assert batch.length[i] == pytest.approx(shortest_path_to_circle(starts[i], (0, 0), 30.0, 12.0, "ccw").length, rel=1e-9)


# ------------------------------------------------------------------------------- properties

coord = st.floats(-200.0, 200.0, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
size = st.floats(0.5, 60.0, allow_nan=False)
direction_st = st.sampled_from(["cw", "ccw", "either"])


def solve(start, center, r, rho, direction):
    return shortest_path_to_circle(start, center, r, rho, direction)


def same(a: float, b: float, scale: float) -> bool:
    return abs(a - b) <= 1e-9 * (scale + abs(a) + abs(b))


@settings(max_examples=120, deadline=None)
@given(coord, coord, angle, coord, coord, size, size, direction_st, coord, coord)
def test_translation(x, y, th, cx, cy, r, rho, direction, tx, ty):
    a = solve((x, y, th), (cx, cy), r, rho, direction).length
    b = solve((x + tx * 100, y + ty * 100, th), (cx + tx * 100, cy + ty * 100), r, rho, direction).length
    assert same(a, b, r + rho)


@settings(max_examples=120, deadline=None)
@given(coord, coord, angle, coord, coord, size, size, direction_st, angle)
def test_rotation(x, y, th, cx, cy, r, rho, direction, rot):
    c, s = math.cos(rot), math.sin(rot)
    a = solve((x, y, th), (cx, cy), r, rho, direction).length
    b = solve((c * x - s * y, s * x + c * y, th + rot), (c * cx - s * cy, s * cx + c * cy), r, rho, direction).length
    assert same(a, b, r + rho + math.hypot(x, y) + math.hypot(cx, cy))


@settings(max_examples=120, deadline=None)
@given(coord, coord, angle, coord, coord, size, size, direction_st, st.floats(0.001, 1000.0))
def test_scaling(x, y, th, cx, cy, r, rho, direction, k):
    a = solve((x, y, th), (cx, cy), r, rho, direction).length
    b = solve((k * x, k * y, th), (k * cx, k * cy), k * r, k * rho, direction).length
    assert same(k * a, b, k * (r + rho))


@settings(max_examples=120, deadline=None)
@given(coord, coord, angle, coord, coord, size, size, st.sampled_from(["cw", "ccw"]))
def test_mirror_swaps_cw_and_ccw(x, y, th, cx, cy, r, rho, direction):
    other = "ccw" if direction == "cw" else "cw"
    a = solve((x, y, th), (cx, cy), r, rho, direction)
    b = solve((x, -y, -th), (cx, -cy), r, rho, other)
    assert same(a.length, b.length, r + rho)
    assert b.direction == other


@settings(max_examples=120, deadline=None)
@given(coord, coord, angle, coord, coord, size, size)
def test_either_is_min_of_both(x, y, th, cx, cy, r, rho):
    cw = solve((x, y, th), (cx, cy), r, rho, "cw")
    ccw = solve((x, y, th), (cx, cy), r, rho, "ccw")
    ei = solve((x, y, th), (cx, cy), r, rho, "either")
    assert same(ei.length, min(cw.length, ccw.length), r + rho)
    assert ei.direction in ("cw", "ccw")


@settings(max_examples=120, deadline=None)
@given(coord, coord, angle, coord, coord, size, size, direction_st)
def test_lower_bound_distance_to_circle(x, y, th, cx, cy, r, rho, direction):
    p = solve((x, y, th), (cx, cy), r, rho, direction)
    assert p.length >= abs(math.hypot(x - cx, y - cy) - r) * (1 - 1e-12) - 1e-9 * (r + rho)


@settings(max_examples=60, deadline=None)
@given(coord, coord, angle, size, size, st.sampled_from(["cw", "ccw"]))
def test_small_problems_against_brute_force(x, y, th, r, rho, direction):
    """Hypothesis-driven spot checks near the circle (where the regimes change)."""
    x, y = x / 20.0, y / 20.0
    assume(math.hypot(x, y) > 0.0)
    p = solve((x * r, y * r, th), (0.0, 0.0), r, rho, direction)
    b = brute_force_to_circle((x * r, y * r, th), (0.0, 0.0), r, rho, direction)
    assert abs(p.length - b) <= REL * max(b, rho), (p.length, b, p.word)


# ------------------------------------------------------------------------------- degenerate starts

DEGENERATE = [
    (dx, dy, th, r, rho, direction)
    for dx, dy in ((0.0, 0.0), (1e-11, 0.0), (-1e-11, 0.0), (0.0, 1e-11), (1e-9, -1e-9), (1e-6, 0.0))
    for th in (0.0, math.pi / 2, 1.0)
    for r, rho in ((3.0, 1.0), (1.0, 3.0), (2.0, 2.0))
    for direction in ("cw", "ccw")
]


@pytest.mark.parametrize("dx,dy,th,r,rho,direction", DEGENERATE)
def test_start_at_or_next_to_the_centre(dx, dy, th, r, rho, direction):
    """Every straight through a start at the centre passes through the centre (found by hypothesis:
    start (1e-11, 0, 0), centre (0, 0), r = 3, rho = 1, cw)."""
    start = (dx, dy, th)
    p = solve(start, (0.0, 0.0), r, rho, direction)
    b = brute_force_to_circle(start, (0.0, 0.0), r, rho, direction)
    assert abs(p.length - b) <= REL * max(b, rho), (p.length, b, p.word)


AIMED = [
    (th, r, rho, direction)
    for th in (0.0, 1e-13, -1e-13, 1e-9, math.pi, math.pi + 1e-13)
    for r, rho in ((1.0, 2.0), (3.0, 1.0), (2.0, 2.0), (5.0, 0.5))
    for direction in ("cw", "ccw")
]


@pytest.mark.parametrize("th,r,rho,direction", AIMED)
def test_start_heading_at_or_next_to_the_centre_line(th, r, rho, direction):
    """Straight-first (SL/SR) optima and their neighbours (found by hypothesis: start (0, 0, 1e-13),
    centre (11, 0), r = 1, rho = 2, cw raised "no candidate path verified")."""
    start = (0.0, 0.0, th)
    p = solve(start, (11.0, 0.0), r, rho, direction)
    b = brute_force_to_circle(start, (11.0, 0.0), r, rho, direction)
    assert abs(p.length - b) <= REL * max(b, rho), (p.length, b, p.word)
