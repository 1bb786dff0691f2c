"""Config-to-config Dubins solver (loiterpath.dubins.c2c): traps, optimality, invariances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath.dubins import DubinsPath, shortest_path
from loiterpath.dubins.c2c import WORDS, c2c_lengths
from reference import c2c_reference, c2c_words, integrate

TAU = 2.0 * math.pi


def pose_err(a, b) -> tuple[float, float]:
    """(position distance, wrapped heading difference) between two poses."""
    return math.hypot(a[0] - b[0], a[1] - b[1]), abs(math.remainder(a[2] - b[2], TAU))


def goal_of(start, word, lengths, rho):
    return integrate(start, list(zip(word, lengths)), rho)


# ---------------------------------------------------------------------------------- traps


def test_quarter_turn_is_not_a_full_loop():
    p = shortest_path((0.0, 0.0, 0.0), (1.0, 1.0, math.pi / 2), 1.0)
    assert p.word == "L"
    assert p.length == pytest.approx(math.pi / 2, rel=1e-12)
    assert pose_err(p.end, (1.0, 1.0, math.pi / 2))[0] < 1e-12


@pytest.mark.parametrize("rho", [1e-3, 1.0, 250.0])
def test_zero_path_and_coincident_circles(rho):
    p = shortest_path((3.0, -2.0, 1.0), (3.0, -2.0, 1.0 + TAU), rho)
    assert p.length == 0.0 and p.word == "" and p.segments == ()
    # same point, heading reversed: d = 0 with a finite answer ending at the goal
    q = shortest_path((3.0, -2.0, 1.0), (3.0, -2.0, 1.0 + math.pi), rho)
    assert 0 < q.length < 3 * math.pi * rho
    e = pose_err(q.end, (3.0, -2.0, 1.0 + math.pi))
    assert e[0] < 1e-9 * rho and e[1] < 1e-9


@pytest.mark.parametrize("k", range(8))
def test_arcs_one_ulp_off_are_not_loops(k):
    """Goals on the start's turn circle, reached by one arc, perturbed by rounding."""
    rho = 7.0
    ang = 0.1 + 0.77 * k
    for kind in "LR":
        start = (1e5, -3e4, 0.3 * k)
        goal = integrate(start, [(kind, ang * rho)], rho)
        goal = tuple(np.nextafter(v, math.inf) for v in goal)
        p = shortest_path(start, goal, rho)
        assert p.length == pytest.approx(ang * rho, rel=1e-9)


def test_tangent_circles_lsr_and_rsl_domain_edge():
    """|C_s - C_g| = 2*rho exactly (sqrt argument ~ -1e-16): a CC path, no NaN."""
    rho = 1.0
    for word in ("LR", "RL"):
        start = (0.0, 0.0, 0.0)
        goal = integrate(start, [(word[0], math.pi * rho), (word[1], 0.5 * math.pi * rho)], rho)
        for g in (goal, tuple(np.nextafter(v, -math.inf) for v in goal), tuple(np.nextafter(v, math.inf) for v in goal)):
            p = shortest_path(start, g, rho)
            assert math.isfinite(p.length)
            assert p.length == pytest.approx(1.5 * math.pi, rel=1e-7)
            assert pose_err(p.end, g)[0] < 1e-7


def test_ccc_asin_domain_edge():
    """Outer circles exactly 4*rho apart (arcsine argument 1 +- 1ulp)."""
    rho = 2.0
    start = (0.0, 0.0, 0.0)
    goal = goal_of(start, "RLR", (0.4 * rho, math.pi * rho, 0.3 * rho), rho)
    for g in (goal, tuple(np.nextafter(v, math.inf) for v in goal)):
        p = shortest_path(start, g, rho)
        assert math.isfinite(p.length)
        assert p.length <= (0.7 + math.pi) * rho + 1e-9
        assert pose_err(p.end, g)[0] < 1e-7


@pytest.mark.parametrize("th1,word", [(-math.pi / 2, "LSR"), (-3 * math.pi / 2, "RSL"), (math.pi / 2, "RSL")])
def test_far_goal_keeps_a_real_tiny_first_arc(th1, word):
    """1.7e7 turn radii away, the straight must be tilted by a real ~6e-8 rad first arc: snapping
    it to 0 as rounding lands one turn radius beside the goal (168 km lever arm)."""
    rho, goal = 0.01, (0.0, 0.0, th1)
    p = shortest_path((-167773.0, 0.0, 0.0), goal, rho)
    assert p.word == word
    assert p.segments[0].length == pytest.approx(rho * rho / 167773.0, rel=1e-3)  # angle rho / d
    assert pose_err(p.end, goal)[0] <= 1e-9
    lens, idx, _ = c2c_lengths(np.array([[-167773.0, 0.0, 0.0]]), np.array([goal]), rho)
    assert WORDS[idx[0]] == word and lens[0] == pytest.approx(p.length, rel=1e-15)


@pytest.mark.parametrize("ratio", [1e7, 1e8, 1e9])
def test_far_goals_end_at_the_goal(ratio):
    """Far goals (up to 1e9 turn radii) end within the coordinates' rounding of the goal."""
    rng = np.random.default_rng(int(math.log10(ratio)))
    for _ in range(200):
        rho = 10.0 ** rng.uniform(-3, 1)
        d = ratio * rho
        s = (rng.uniform(-d, d), rng.choice([0.0, rng.uniform(-d, d)]), rng.choice([0.0, rng.uniform(-7, 7)]))
        g = (0.0, rng.choice([0.0, rng.uniform(-3, 3) * rho]), rng.choice([-math.pi / 2, math.pi, rng.uniform(-7, 7)]))
        p = shortest_path(s, g, rho)
        mag = max(abs(s[0]), abs(s[1]), abs(g[0]), abs(g[1]))
        assert pose_err(p.end, g)[0] <= 64 * 2.2e-16 * mag + 1e-12 * rho


def test_ties_are_deterministic_first_in_word_order():
    # the problem is its own mirror image, so L- and R-words tie in pairs
    start, goal, rho = (0.0, 0.0, 0.0), (-5.0, 0.0, math.pi), 1.0
    per_word = {}
    for word, lens in c2c_words(start, goal, rho):
        per_word[word] = min(per_word.get(word, math.inf), sum(lens))
    best = min(per_word.values())
    tied = [w for w in WORDS if w in per_word and per_word[w] <= best * (1 + 1e-12)]
    assert len(tied) >= 2  # the case really is a tie
    lengths, idx, _ = c2c_lengths(np.array([start] * 3), np.array([goal] * 3), rho)
    assert idx.tolist() == [WORDS.index(tied[0])] * 3
    p = shortest_path(start, goal, rho)
    assert p.word == tied[0]
    assert p.length == pytest.approx(best, rel=1e-12)


# ---------------------------------------------------------------------------------- optimality


EXAMPLES = {
    "LSL": (1.0, 6.0, 1.2),
    "RSR": (0.8, 5.0, 2.0),
    "LSR": (1.1, 4.0, 0.9),
    "RSL": (0.7, 3.0, 1.3),
    "RLR": (0.4, 4.5, 0.5),
    "LRL": (0.6, 4.2, 0.3),
}


@pytest.mark.parametrize("word", WORDS)
def test_every_word_wins_somewhere(word):
    rho = 3.0
    start = (10.0, -4.0, 0.7)
    lens = tuple(v * rho for v in EXAMPLES[word])
    goal = goal_of(start, word, lens, rho)
    p = shortest_path(start, goal, rho)
    assert p.word == word
    for a, b in zip(p.segments, lens):
        assert a.length == pytest.approx(b, rel=1e-9)
    lengths, idx, seg = c2c_lengths(np.array([start]), np.array([goal]), rho)
    assert WORDS[idx[0]] == word
    np.testing.assert_allclose(seg[0], lens, rtol=1e-9)


def random_poses(rng, n, scale):
    return np.column_stack([rng.uniform(-scale, scale, (n, 2)), rng.uniform(-10, 10, n)])


@pytest.mark.parametrize("scale,offset", [(1.0, 0.0), (30.0, 0.0), (300.0, 1e5)])
def test_against_independent_reference(scale, offset):
    rng = np.random.default_rng(7 + int(scale))
    n = 600
    s = random_poses(rng, n, scale)
    g = random_poses(rng, n, scale)
    s[:, :2] += offset
    g[:, :2] += offset
    rho = rng.uniform(0.2, 5.0, n) * (scale / 3)
    lengths, idx, seg = c2c_lengths(s, g, rho)
    counts = np.bincount(idx, minlength=6)
    assert np.all(counts > 0) or scale > 1.0  # every word wins on close-range problems
    for i in range(n):
        ref_len, ref_word, _ = c2c_reference(tuple(s[i]), tuple(g[i]), float(rho[i]), verify=True)
        tol = 1e-9 * (ref_len + rho[i]) + 1e-9 * offset * 1e-3
        assert abs(lengths[i] - ref_len) <= tol, (i, lengths[i], ref_len, ref_word, WORDS[idx[i]])
        p = shortest_path(s[i], g[i], rho[i])
        assert p.length == pytest.approx(lengths[i], rel=1e-12, abs=1e-12)
        e = pose_err(p.end, g[i])
        assert e[0] <= 1e-9 * (scale + rho[i]) + 1e-14 * offset
        assert e[1] <= 1e-9
        assert np.isclose(seg[i].sum(), lengths[i], rtol=1e-14)


def test_batch_shapes_and_broadcast():
    rng = np.random.default_rng(3)
    s = random_poses(rng, 5, 10.0)
    g = np.array([1.0, 2.0, 0.5])
    L, idx, seg = c2c_lengths(s, g, 2.0)
    assert L.shape == (5,) and idx.shape == (5,) and seg.shape == (5, 3)
    for i in range(5):
        assert shortest_path(s[i], g, 2.0).length == pytest.approx(L[i], rel=1e-12)
    L1, _, _ = c2c_lengths(s[0], g, np.array([2.0]))
    assert L1.shape == (1,) and L1[0] == pytest.approx(L[0])


# ---------------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "args,name",
    [
        (((0, 0, 0), (1, 1, 0), 0.0), "turn_radius"),
        (((0, 0, 0), (1, 1, 0), -1.0), "turn_radius"),
        (((0, 0, 0), (1, 1, 0), math.nan), "turn_radius"),
        (((0, math.inf, 0), (1, 1, 0), 1.0), "start"),
        (((0, 0), (1, 1, 0), 1.0), "start"),
        (((0, 0, 0), (1, 1, 0, 3), 1.0), "goal"),
        (((0, 0, 0), "abc", 1.0), "goal"),
    ],
)
def test_bad_input_names_the_argument(args, name):
    with pytest.raises(ValueError, match=name):
        shortest_path(*args)


def test_batch_bad_input():
    with pytest.raises(ValueError, match="goal"):
        c2c_lengths(np.zeros((3, 3)), np.zeros((2, 3)), 1.0)
    with pytest.raises(ValueError, match="turn_radius"):
        c2c_lengths(np.zeros((3, 3)), np.zeros((3, 3)), np.array([1.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="start"):
        c2c_lengths(np.full((2, 3), np.nan), np.zeros((2, 3)), 1.0)


def test_path_is_immutable():
    p = shortest_path((0, 0, 0), (5, 5, 1), 1.0)
    assert isinstance(p, DubinsPath) and p.direction is None
    with pytest.raises(Exception):
        p.turn_radius = 2.0  # type: ignore[misc]


# ---------------------------------------------------------------------------------- invariances

coord = st.floats(-50.0, 50.0, allow_nan=False)
angle = st.floats(-7.0, 7.0, allow_nan=False)
radius = st.floats(0.2, 20.0, allow_nan=False)
poses = st.tuples(coord, coord, angle)


def close(a: float, b: float, scale: float) -> bool:
    return abs(a - b) <= 1e-9 * (scale + abs(a) + abs(b))


@settings(max_examples=150, deadline=None)
@given(poses, poses, radius)
def test_end_pose_is_goal(s, g, rho):
    p = shortest_path(s, g, rho)
    e = pose_err(p.end, g)
    assert e[0] <= 1e-9 * (rho + 100.0)
    assert e[1] <= 1e-9
    assert all(seg.length > 0 for seg in p.segments)
    assert p.length <= math.hypot(g[0] - s[0], g[1] - s[1]) + 4 * math.pi * rho + 1e-9


@settings(max_examples=150, deadline=None)
@given(poses, poses, radius, coord, coord, angle)
def test_translation_and_rotation(s, g, rho, tx, ty, rot):
    base = shortest_path(s, g, rho).length
    c, sn = math.cos(rot), math.sin(rot)

    def move(p):
        return (c * p[0] - sn * p[1] + tx, sn * p[0] + c * p[1] + ty, p[2] + rot)

    moved = shortest_path(move(s), move(g), rho).length
    assert close(base, moved, 100.0 + rho) or _discontinuous(s, g, rho)


@settings(max_examples=150, deadline=None)
@given(poses, poses, radius, st.floats(0.01, 100.0))
def test_scaling(s, g, rho, k):
    base = shortest_path(s, g, rho).length
    scaled = shortest_path((k * s[0], k * s[1], s[2]), (k * g[0], k * g[1], g[2]), k * rho).length
    assert close(k * base, scaled, k * (100.0 + rho)) or _discontinuous(s, g, rho)


@settings(max_examples=150, deadline=None)
@given(poses, poses, radius)
def test_mirror_and_reversal(s, g, rho):
    p = shortest_path(s, g, rho)
    m = shortest_path((s[0], -s[1], -s[2]), (g[0], -g[1], -g[2]), rho)
    assert close(p.length, m.length, 100.0 + rho)
    # flying the path backwards: from the goal facing back, to the start facing back
    r = shortest_path((g[0], g[1], g[2] + math.pi), (s[0], s[1], s[2] + math.pi), rho)
    assert close(p.length, r.length, 100.0 + rho) or _discontinuous(s, g, rho)


def _discontinuous(s, g, rho) -> bool:
    """True when the Dubins distance jumps within rounding of this problem (a measure-zero set)."""
    base = c2c_reference(s, g, rho)[0]
    for dx in (-1e-9, 1e-9):
        for dth in (-1e-9, 1e-9):
            other = c2c_reference(s, (g[0] + dx * (rho + 100), g[1], g[2] + dth), rho)[0]
            if abs(other - base) > 1e-6 * (base + rho):
                return True
    return False
