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


# ------------------------------------------------------------------------------- near-tangent CC

# Starts on the circle (rho < r/2) whose optimum is a tiny near-tangent CC path. The reference used
# to accept LSR/RSL with the two turn circles up to 1e-14 relative short of tangency, the straight
# clipped to 0: such a "path" misses its goal, and the golden section over arrival angles found
# these near misses 1e-9..4e-9 (relative to max(length, rho)) shorter than the true optimum, so
# the exact solver failed against it. Found by seeded construction (below); the number after each
# case is the old reference's error.
NEAR_TANGENT_CC = [
    ((93.9001453570303, 47.293282382275876, 2.340226173190479), (84.8547457601874, 38.53242366194132),
     12.592533477590113, 5.831552635477941, "ccw"),  # -3.88e-09
    ((31.227390170232184, -39.645551248544145, 5.071708783013518), (74.79649218021953, -23.280395364058833),
     46.54121804465573, 17.065268086852964, "ccw"),  # -3.21e-09
    ((55.412242359136265, -86.18574888094943, 3.7572979507218687), (52.070352561487795, -81.46198915698733),
     5.786374802011489, 2.7458297762491775, "cw"),  # -3.19e-09
    ((33.405261978758816, 95.18917975846107, 1.8832988294992052), (41.48818469124046, 97.80078165121543),
     8.494357187108971, 2.465156380547366, "cw"),  # -3.13e-09
    ((23.56722480094905, 12.874649204457688, 7.755752485984944), (11.083860811041674, 14.104988014270631),
     12.543847499529324, 1.4871147849130222, "ccw"),  # -2.62e-09
    ((73.07675291423912, 0.4462896261974887, 3.759491687676205), (69.56743987093571, 5.383679981866308),
     6.057483104404903, 2.1394778741675853, "cw"),  # -2.58e-09
    ((-55.09101059014433, 0.39444743499783996, 1.9804326005656354), (-17.529132556463423, 16.704411343485177),
     40.950086741218016, 13.925044468531649, "cw"),  # -2.46e-09
    ((170.29371447010527, -35.642458228581724, -1.3557428890227325), (99.83102035787857, -51.03295509705559),
     72.12391181440267, 28.003066603720654, "cw"),  # -2.38e-09
]


def near_tangent_cc_suite(n: int, seed: int):
    """``n`` seeded starts on the circle with the heading 1e-5..1e-1 rad off the arrival tangent
    (rho < r/2, centres within 100 m of the origin): the optimum is a tiny CC path near tangency."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        r = float(10 ** rng.uniform(0.5, 3))
        rho = r * float(rng.uniform(0.05, 0.48))
        c = rng.uniform(-100.0, 100.0, 2)
        a = float(rng.uniform(0, TAU))
        direction = str(rng.choice(["cw", "ccw"]))
        delta = float(rng.choice([-1, 1]) * 10 ** rng.uniform(-5, -1))
        th = a + (math.pi / 2 if direction == "ccw" else -math.pi / 2) + delta
        start = (float(c[0] + r * math.cos(a)), float(c[1] + r * math.sin(a)), th)
        out.append((start, (float(c[0]), float(c[1])), r, rho, direction))
    return out


@pytest.mark.parametrize("start,center,r,rho,direction", NEAR_TANGENT_CC)
def test_near_tangent_cc_regressions(start, center, r, rho, direction):
    p = solve(start, center, r, rho, direction)
    b = brute_force_to_circle(start, center, r, rho, direction)
    assert p.word in ("LR", "RL"), p.word
    assert abs(p.length - b) <= REL * max(b, rho), (p.length, b, (b - p.length) / max(b, rho))
    off, dth = arrival_errors(p, center, r)
    assert off <= 1e-12 * r and dth <= 1e-9


@pytest.mark.parametrize("seed", [5, 6])
def test_near_tangent_cc_suite(seed):
    failures = []
    for start, center, r, rho, direction in near_tangent_cc_suite(40, seed):
        p = solve(start, center, r, rho, direction)
        b = brute_force_to_circle(start, center, r, rho, direction)
        if abs(p.length - b) > REL * max(b, rho):
            failures.append(f"{(start, center, r, rho, direction)!r}: {p.word} {p.length!r} vs brute force {b!r}")
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("e", [0.0, 1e-16, 2e-15, 5e-15, 9e-15, 2e-14])
def test_reference_rejects_lsr_short_of_tangency(e):
    """The reference's mixed words need the full 2 rho between the turn circles: short of it the
    straight would be clipped to 0 and the "path" would miss its goal."""
    from reference import c2c_length, c2c_words

    rho = 10.0
    D = 2.0 * rho * (1.0 - e)  # start (0, 0, 0): left circle at (0, rho); goal's right circle at D
    th1 = 2.1
    cg = (D * math.cos(0.7), rho + D * math.sin(0.7))
    goal = (cg[0] - rho * math.sin(th1), cg[1] + rho * math.cos(th1), th1)
    dist = math.hypot(cg[0], cg[1] - rho)
    mixed = [lens for word, lens in c2c_words((0.0, 0.0, 0.0), goal, rho) if word == "LSR"]
    if dist < 2.0 * rho:
        assert not mixed
    for lens in mixed:
        end = integrate((0.0, 0.0, 0.0), list(zip("LSR", lens)), rho)
        assert math.hypot(end[0] - goal[0], end[1] - goal[1]) <= 1e-13 * rho
    assert c2c_length((0.0, 0.0, 0.0), goal, rho) == pytest.approx(
        min(sum(lens) for _, lens in c2c_words((0.0, 0.0, 0.0), goal, rho)), rel=1e-15)


# ------------------------------------------------------------------------------- bit for bit

@pytest.mark.parametrize("ratio,where", REGIMES)
def test_batch_and_scalar_agree_bit_for_bit(ratio, where):
    """The two solvers run the same formulas in the same order: identical floats, words and
    directions; and the scalar solver's path is the object DubinsPath(...) itself would build."""
    from loiterpath.dubins import DubinsPath, Segment

    suite = random_suite(ratio, where, 60, 4242 + 7 * RATIO_REGIMES.index(ratio) + START_REGIMES.index(where))
    starts = np.array([p["start"] for p in suite])
    centers = np.array([p["center"] for p in suite])
    radii = np.array([p["radius"] for p in suite])
    rhos = np.array([p["turn_radius"] for p in suite])
    for direction in ("cw", "ccw", "either"):
        batch = shortest_paths_to_circle(starts, centers, radii, rhos, direction)
        for i, p in enumerate(suite):
            one = shortest_path_to_circle(p["start"], p["center"], p["radius"], p["turn_radius"], direction)
            segs = [s.length for s in one.segments]
            assert list(batch.segment_lengths[i][: len(segs)]) == segs, (i, direction)
            assert not batch.segment_lengths[i][len(segs):].any()
            assert batch.word[i] == one.word and batch.direction[i] == one.direction
            built = DubinsPath(start=one.start, segments=tuple(Segment(s.kind, s.length) for s in one.segments),
                               turn_radius=one.turn_radius, direction=one.direction)
            assert built == one and built.junctions == one.junctions and built.end == one.end
            assert batch.path(i) == one and batch.path(i).junctions == one.junctions
