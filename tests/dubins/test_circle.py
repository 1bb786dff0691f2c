"""The analytic solver to a circle: the paper's cases A-D, hand-checkable cases of every regime,
arrival geometry, scalar == batch, input errors."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from loiterpath.dubins import BatchPaths, DubinsPath, shortest_path_to_circle, shortest_paths_to_circle
from reference import brute_force_to_circle

TAU = 2.0 * math.pi
CCC = {"RLR", "LRL"}
CSC = {"RSR", "RSL", "LSR", "LSL"}
FAMILY = CCC | CSC | {"SR", "SL", "RL", "LR", "R", "L", ""}


def arrival_error(path: DubinsPath, center, radius):
    """(|distance to centre - r| in m, heading error in rad vs the tangent of path.direction)."""
    x, y, th = path.end
    dx, dy = x - center[0], y - center[1]
    tangent = math.atan2(dy, dx) + (math.pi / 2 if path.direction == "ccw" else -math.pi / 2)
    return abs(math.hypot(dx, dy) - radius), abs(math.remainder(th - tangent, TAU))


def random_problems(n: int, seed: int):
    """Problems of every regime (rho/r from 0.05 to 4; start inside, on and outside the circle)."""
    rng = np.random.default_rng(seed)
    r = rng.choice([1.0, 30.0, 400.0], n)
    rho = r * rng.choice([0.1, 0.3, 0.5, 0.8, 1.0, 1.5, 3.0], n) * rng.uniform(0.9, 1.1, n)
    rho = np.where(rng.random(n) < 0.15, r, rho)
    d = r * np.where(rng.random(n) < 0.2, 1.0, rng.uniform(0.0, 6.0, n))
    a = rng.uniform(0.0, TAU, n)
    centers = rng.uniform(-1e5, 1e5, (n, 2)) * (rng.random((n, 1)) < 0.5)
    starts = np.column_stack([centers[:, 0] + d * np.cos(a), centers[:, 1] + d * np.sin(a),
                              rng.uniform(-7.0, 7.0, n)])
    return starts, centers, r, rho


# ------------------------------------------------------------------------------ paper cases


def test_case_a_ccc_both_directions():
    # rho = r = 1, start (-0.2, -0.5, pi/2): both directions are CCC paths.
    start = (-0.2, -0.5, math.pi / 2)
    for direction in ("cw", "ccw"):
        p = shortest_path_to_circle(start, (0, 0), 1.0, 1.0, direction)
        assert p.word in CCC, (direction, p.word)
        assert p.direction == direction
        b = brute_force_to_circle(start, (0, 0), 1.0, 1.0, direction)
        assert p.length == pytest.approx(b, rel=1e-9)
        (x1, y1, _), (x2, y2, _) = p.junctions[1], p.junctions[2]
        assert abs(x1 * y2 - y1 * x2) < 1e-12  # junctions collinear with the centre


def test_case_b_csc_tie_between_directions():
    # rho = r = 1, start (-5, 0, 3pi/2): CSC; the mirror about the x axis makes cw and ccw equal.
    start = (-5.0, 0.0, 1.5 * math.pi)
    expected = (math.pi / 2 + math.asin(0.25)) + (math.sqrt(15) - math.sqrt(3)) + math.pi / 3
    cw = shortest_path_to_circle(start, (0, 0), 1.0, 1.0, "cw")
    ccw = shortest_path_to_circle(start, (0, 0), 1.0, 1.0, "ccw")
    assert (cw.word, ccw.word) == ("LSL", "LSR")
    assert cw.length == pytest.approx(expected, rel=1e-12)
    assert ccw.length == pytest.approx(expected, rel=1e-12)
    for p in (cw, ccw):
        x, y, th = p.junctions[1]
        assert abs(-x * math.sin(th) + y * math.cos(th)) < 1e-12  # straight aims at the centre
    assert shortest_path_to_circle(start, (0, 0), 1.0, 1.0).length == pytest.approx(expected, rel=1e-12)


def test_case_c_internal_tangency():
    # r = 2, rho = 0.5 (< r/2), start (-0.5, 0, pi/2): the last arc is inside the circle.
    start = (-0.5, 0.0, math.pi / 2)
    expected = math.pi / 6 + (math.sqrt(2) - math.sqrt(0.75)) + 0.5 * (math.pi - math.acos(1 / 3))
    lsl = shortest_path_to_circle(start, (0, 0), 2.0, 0.5, "ccw")
    lsr = shortest_path_to_circle(start, (0, 0), 2.0, 0.5, "cw")
    assert (lsl.word, lsr.word) == ("LSL", "LSR")
    assert lsl.length == pytest.approx(expected, rel=1e-12)
    assert lsr.length == pytest.approx(expected, rel=1e-12)
    # internal: the last arc's centre is r - rho from the circle's centre
    cx, cy = lsl.arc_centers()[-1]
    assert math.hypot(cx, cy) == pytest.approx(1.5, rel=1e-12)


def test_case_d_isolated_single_arc():
    # rho = 2, r = 1: the start's right turn circle touches the target: one right arc of length pi.
    d = math.radians
    start = (math.cos(d(269.5)) + 2 * math.cos(d(179.5)), math.sin(d(269.5)) + 2 * math.sin(d(179.5)), d(89.5))
    p = shortest_path_to_circle(start, (0, 0), 1.0, 2.0, "cw")
    assert p.word == "R"
    assert p.length == pytest.approx(math.pi, rel=1e-12)
    off, dth = arrival_error(p, (0, 0), 1.0)
    assert off < 1e-12 and dth < 1e-12
    assert shortest_path_to_circle(start, (0, 0), 1.0, 2.0, "either").word == "R"
    # the same far away from the origin
    c = (81234.5, -43210.25)
    q = shortest_path_to_circle((start[0] + c[0], start[1] + c[1], start[2]), c, 1.0, 2.0, "cw")
    assert q.word == "R" and q.length == pytest.approx(math.pi, rel=1e-9)


# ------------------------------------------------------------------------- hand-checked regimes


def test_straight_at_the_centre_then_external_arc():
    # Heading straight at the centre from 10 m: S then the arc tangent to the line and the circle.
    p = shortest_path_to_circle((-10.0, 0.0, 0.0), (0, 0), 1.0, 1.0, "ccw")
    assert p.word == "SR"
    assert p.length == pytest.approx(10 - math.sqrt(3) + math.pi / 3, rel=1e-12)
    q = shortest_path_to_circle((-10.0, 0.0, 0.0), (0, 0), 1.0, 1.0, "cw")
    assert q.word == "SL" and q.length == pytest.approx(p.length, rel=1e-12)


def test_start_at_the_centre_internal_arc():
    # rho < r/2, start at the centre: straight out, then the internal arc (pi - acos(rho/(r-rho))).
    p = shortest_path_to_circle((0.0, 0.0, 0.0), (0, 0), 10.0, 2.0, "ccw")
    assert p.word == "SL"
    assert p.length == pytest.approx(math.sqrt(60) + 2 * (math.pi - math.acos(0.25)), rel=1e-12)


def test_half_circle_onto_the_circle():
    # rho = r = 1: the left circle of (3, 0, north) touches the target at (1, 0) heading south (cw).
    p = shortest_path_to_circle((3.0, 0.0, math.pi / 2), (0, 0), 1.0, 1.0, "cw")
    assert p.word == "L" and p.length == pytest.approx(math.pi, rel=1e-12)
    assert p.end[0] == pytest.approx(1.0) and abs(p.end[1]) < 1e-12


def test_start_just_past_the_centre_on_its_line():
    # The start line passes through the centre and the centre lies (to rounding) on the start's
    # turn circle: the tangent length from the centre, 1e-11 m, must not cancel to 0 (a full loop).
    for t in (0.0, 5600.0):
        p = shortest_path_to_circle((1e-11, t, 0.0), (0.0, t), 3.0, 1.0, "cw")
        assert p.word == "SR"
        assert p.length == pytest.approx(math.sqrt(3) - 1e-11 + 2 * math.pi / 3, rel=1e-15)


def test_already_on_the_circle():
    p = shortest_path_to_circle((1.0, 0.0, math.pi / 2), (0, 0), 1.0, 0.3, "ccw")
    assert p.word == "" and p.length == 0.0 and p.direction == "ccw"
    assert shortest_path_to_circle((0.0, -5.0, 2 * math.pi), (0, 0), 5.0, 9.0, "either").word == ""
    q = shortest_path_to_circle((1.0, 0.0, math.pi / 2), (0, 0), 1.0, 0.3, "cw")
    assert q.length > 0 and q.direction == "cw"


def test_no_spurious_full_loop():
    # the start already points along the line through the centre: no 2*pi first arc
    for k in (1.0, 1e3):
        p = shortest_path_to_circle((k * 3.0, k * 4.0, math.atan2(-4.0, -3.0)), (0, 0), k * 1.0, k * 0.5, "ccw")
        assert p.word == "SR"
        assert p.length == pytest.approx(k * (5 - math.sqrt(1.5**2 - 0.25) + 0.5 * math.acos(0.5 / 1.5)), rel=1e-12)


def test_already_on_the_circle_far_from_the_origin():
    # the start is on the circle up to the rounding of coordinates near 1e5 m
    c = (89665.69065835502, 24376.71855927656)
    a = 4.783954598027405 - math.pi / 2
    start = (c[0] + math.cos(a), c[1] + math.sin(a), a + math.pi / 2)
    p = shortest_path_to_circle(start, c, 1.0, 1.0, "ccw")
    assert p.word == "" and p.length == 0.0
    q = shortest_path_to_circle((start[0], start[1], start[2] + math.pi), c, 1.0, 1.0, "either")
    assert q.word == "" and q.direction == "cw"


@pytest.mark.parametrize(
    "start,center,r,rho,direction,word,expected",
    [
        ((-7274.380534575897, -9602.550990754342, -1.3602076182384182), (-7377.944289932697, -9624.561431305876),
         105.87686676926012, 34.83379490432691, "either", "RL", 0.135744420799569),
        ((-40332.7698599803, 6926.394677700392, 1.827528923125552), (-40362.42888265413, 6918.620277979455),
         30.66103254927642, 15.367377502925386, "ccw", "RL", 0.0115018153348248),
    ],
)
def test_near_tangent_cc_is_not_undercut(start, center, r, rho, direction, word, expected):
    # Nearly tangent turn circles; the expected optimum is the RL evaluated in 50-digit arithmetic
    # from these exact float inputs. (A search that accepts turn circles 1e-14 short of touching
    # finds near-miss "paths" 5e-9 and 1.4e-7 shorter, ending 7e-13 / 3e-13 m off; this must not.)
    p = shortest_path_to_circle(start, center, r, rho, direction)
    assert p.word == word
    assert p.length == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(
    "start,r,rho,direction",
    [
        ((0.5, 0.2, 1.0), 1.0, 2.5, "cw"),  # rho > r, inside
        ((2.5, -1.0, 3.0), 1.0, 2.5, "ccw"),  # rho > r, outside
        ((0.0, 1.0, 0.0), 1.0, 1.0, "ccw"),  # rho = r, on, tangent but wrong way round
        ((0.3, 0.1, -2.0), 1.0, 0.7, "either"),  # rho < r, inside
        ((0.0, -1.0, 0.4), 1.0, 0.7, "cw"),  # rho < r, on
        ((4.0, 3.0, 2.0), 1.0, 0.2, "ccw"),  # rho < r/2, outside
        ((0.1, -0.6, 1.0), 1.0, 0.2, "cw"),  # rho < r/2, inside
    ],
)
def test_regimes_against_brute_force(start, r, rho, direction):
    p = shortest_path_to_circle(start, (0.0, 0.0), r, rho, direction)
    b = brute_force_to_circle(start, (0.0, 0.0), r, rho, direction)
    assert p.length == pytest.approx(b, rel=1e-9, abs=1e-12)
    assert p.word in FAMILY


# -------------------------------------------------------------------------- arrival, structure


def test_random_paths_end_tangent_on_the_circle():
    starts, centers, r, rho = random_problems(600, 3)
    words = set()
    for i in range(len(r)):
        for direction in ("cw", "ccw", "either"):
            p = shortest_path_to_circle(starts[i], centers[i], r[i], rho[i], direction)
            scale = r[i] + rho[i] + math.hypot(*(starts[i, :2] - centers[i]))
            off, dth = arrival_error(p, centers[i], r[i])
            assert off <= 1e-9 * scale and dth <= 1e-9, (i, direction, p)
            assert p.word in FAMILY and all(s.length > 0 for s in p.segments)
            if direction != "either":
                assert p.direction == direction
            assert p.length >= abs(math.hypot(*(starts[i, :2] - centers[i])) - r[i]) * (1 - 1e-12)
            words.add(p.word)
    assert {"RL", "LR", "RLR", "LRL"} <= words and len(words & CSC) == 4


def test_either_is_the_shorter_direction():
    starts, centers, r, rho = random_problems(200, 4)
    for i in range(len(r)):
        args = (starts[i], centers[i], r[i], rho[i])
        e = shortest_path_to_circle(*args, "either")
        assert e.length == min(shortest_path_to_circle(*args, d).length for d in ("cw", "ccw"))


# ----------------------------------------------------------------------------- scalar == batch


@pytest.mark.parametrize("direction", ["cw", "ccw", "either"])
def test_batch_equals_scalar_exactly(direction):
    starts, centers, r, rho = random_problems(500, 5)
    b = shortest_paths_to_circle(starts, centers, r, rho, direction)
    assert isinstance(b, BatchPaths) and len(b) == 500
    assert b.length.shape == (500,) and b.segment_lengths.shape == (500, 3)
    for i in range(500):
        p = shortest_path_to_circle(starts[i], centers[i], r[i], rho[i], direction)
        assert b.word[i] == p.word and b.direction[i] == p.direction
        segs = [s.length for s in p.segments]
        assert list(b.segment_lengths[i, : len(segs)]) == segs  # bit for bit
        assert not np.any(b.segment_lengths[i, len(segs):])
        assert b.path(i) == p
        assert b.length[i] == pytest.approx(p.length, rel=1e-15)


def test_batch_broadcasting_and_paper_cases():
    d = math.radians
    case_d = (math.cos(d(269.5)) + 2 * math.cos(d(179.5)), math.sin(d(269.5)) + 2 * math.sin(d(179.5)), d(89.5))
    starts = np.array([[-0.2, -0.5, math.pi / 2], [-5.0, 0.0, 1.5 * math.pi], case_d])
    b = shortest_paths_to_circle(starts, (0.0, 0.0), [1.0, 1.0, 1.0], np.array([1.0, 1.0, 2.0]), "cw")
    assert list(b.word) == ["LRL", "LSL", "R"]
    assert b.length[2] == pytest.approx(math.pi, rel=1e-12)
    assert list(b.direction) == ["cw"] * 3
    one = shortest_paths_to_circle(starts[:1], np.zeros((1, 2)), 1.0, 1.0)
    assert len(one) == 1 and one.path(0).word in CCC
    empty = shortest_paths_to_circle(np.zeros((0, 3)), (0.0, 0.0), 1.0, 1.0)
    assert len(empty) == 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        b.length = None  # type: ignore[misc]


# --------------------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(radius=0.0), "radius"),
        (dict(radius=-1.0), "radius"),
        (dict(radius=math.nan), "radius"),
        (dict(turn_radius=0.0), "turn_radius"),
        (dict(turn_radius=math.inf), "turn_radius"),
        (dict(direction="up"), "direction"),
        (dict(start=(1.0, 2.0)), "start"),
        (dict(start=(1.0, math.nan, 0.0)), "start"),
        (dict(start="abc"), "start"),
        (dict(center=(1.0, 2.0, 3.0)), "center"),
        (dict(center=(math.inf, 0.0)), "center"),
    ],
)
def test_scalar_bad_input(kwargs, name):
    args = dict(start=(5.0, 0.0, 0.0), center=(0.0, 0.0), radius=1.0, turn_radius=1.0, direction="cw")
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        shortest_path_to_circle(**args)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(starts=np.zeros((2, 2))), "starts"),
        (dict(starts=np.zeros(3)), "starts"),
        (dict(centers=np.zeros((2, 3))), "centers"),
        (dict(centers=np.zeros((3, 2))), "centers"),
        (dict(radii=[1.0, 0.0]), "radii"),
        (dict(radii=np.ones((2, 1))), "radii"),
        (dict(turn_radii=[1.0, -2.0]), "turn_radii"),
        (dict(turn_radii=[1.0, math.nan]), "turn_radii"),
        (dict(direction="left"), "direction"),
    ],
)
def test_batch_bad_input(kwargs, name):
    args = dict(starts=np.array([[5.0, 0.0, 0.0], [0.0, 3.0, 1.0]]), centers=(0.0, 0.0), radii=1.0,
                turn_radii=1.0, direction="ccw")
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        shortest_paths_to_circle(**args)


# ------------------------------------------------------------------ far starts, extreme scales

FAR_CASES = [
    # (start, centre, r, rho, direction): fuzzing finds (crashes with RuntimeError, or SL 14 r off)
    ((1e6 - 281.23798257671297, 1e6 + 0.0007236935198307037, 0.0), (1e6, 1e6), 1e-3, 1e-3, "cw"),
    ((-399327.6004039324, 1.9098709664082902, 1e-12), (0.0, 0.0), 0.0010609473070529996,
     0.001461206007365891, "cw"),
    ((-399327.6004039324, 1.9098709664082902, 1e-12), (0.0, 0.0), 0.0010609473070529996,
     0.001461206007365891, "either"),
    ((-51499.51120722847, -0.056873681814488396, -1e-12), (0.0, 0.0), 0.0035567293297894815,
     0.001289973081357366, "ccw"),
]


def _far_tolerance(start, center, r) -> float:
    """What double precision allows at the end of a path flown from ``start``: a few thousand
    rounding units of the distance flown and of the coordinates (a straight of length d ends
    within ~eps * d of where it should, whatever the solver does)."""
    d = math.hypot(start[0] - center[0], start[1] - center[1])
    mag = max(abs(start[0]), abs(start[1]), abs(center[0]), abs(center[1]))
    return 1e-12 * (d + mag) + 1e-12 * r


@pytest.mark.parametrize("start,center,r,rho,direction", FAR_CASES)
def test_far_start_small_circle_regressions(start, center, r, rho, direction):
    p = shortest_path_to_circle(start, center, r, rho, direction)
    off, _ = arrival_error(p, center, r)
    assert off <= _far_tolerance(start, center, r)
    assert off <= 1e-6 * r  # and on the circle, well within its own size
    # a real first arc tilts the straight: it is never snapped to 0
    assert p.word in CSC
    b = shortest_paths_to_circle(np.array([start]), np.array([center]), r, rho, direction)
    assert b.word[0] == p.word and list(b.segment_lengths[0]) == [s.length for s in p.segments]


@pytest.mark.parametrize("ratio", [1e6, 1e8, 1e10, 1e13])
def test_far_starts_end_on_the_circle(ratio):
    """Starts 1e6 .. 1e13 turn radii away, headings on or 1e-12 off an axis, circles at the
    origin and at 1e6 m: never a crash, the end within double precision of the circle; the batch
    solver gives the same floats."""
    rng = np.random.default_rng(int(math.log10(ratio)))
    n = 150
    s = 10.0 ** rng.uniform(-3, 2, n)
    r = s * 10.0 ** rng.uniform(-1, 1, n)
    rho = np.where(rng.random(n) < 0.2, r, s * 10.0 ** rng.uniform(-1, 1, n))
    d = np.minimum(r, rho) * ratio * rng.uniform(1.0, 10.0, n)
    a = np.where(rng.random(n) < 0.5, rng.uniform(0.0, TAU, n), rng.choice([0.0, math.pi / 2, math.pi], n))
    off = rng.choice([0.0, 1e6], n)
    centers = np.column_stack([off, off])
    th = rng.choice([0.0, math.pi / 2, math.pi, -math.pi / 2], n) + rng.choice([0.0, 1e-12, -1e-12], n)
    th = np.where(rng.random(n) < 0.3, rng.uniform(-7.0, 7.0, n), th)
    starts = np.column_stack([off + d * np.cos(a) + rng.choice([0.0, 1e-3], n) * s,
                              off + d * np.sin(a) + rng.choice([0.0, 1e-3, -1.0], n) * s, th])
    for direction in ("cw", "ccw", "either"):
        b = shortest_paths_to_circle(starts, centers, r, rho, direction)
        for i in range(n):
            start, center = tuple(starts[i]), tuple(centers[i])
            p = shortest_path_to_circle(start, center, r[i], rho[i], direction)
            assert arrival_error(p, center, r[i])[0] <= _far_tolerance(start, center, r[i]), (i, direction)
            if direction != "either":
                assert p.direction == direction
            assert b.word[i] == p.word
            assert list(b.segment_lengths[i, : len(p.segments)]) == [sg.length for sg in p.segments]


def test_unverifiable_problem_is_a_value_error_when_ill_conditioned(monkeypatch):
    """If no candidate verified (never seen), a problem far beyond 1e6 radii is reported as
    ill-conditioned (ValueError naming the ratio); a well-conditioned one stays an internal error."""
    from loiterpath.dubins import _families, _scalar

    monkeypatch.setattr(_families, "verify", lambda ops, x, *a: np.zeros(np.shape(x), bool) if np.ndim(x) else False)
    # the fast kernel's verification may be compiled (numba), out of the patch's reach: make it
    # decline, as it does when its pick does not verify (test_scalar_fast shows that it does)
    monkeypatch.setattr(_scalar, "_entry", lambda *a: (_scalar.DECLINED, 0.0, 0.0, 0.0))
    monkeypatch.setattr(_scalar, "solve_rows", lambda *a: a[-4].fill(_scalar.DECLINED))
    far = ((-4e5, 1.9, 0.0), (0.0, 0.0), 1e-3, 1.5e-3)
    with pytest.raises(ValueError, match=r"ill-conditioned.*4e\+08 times min\(radius, turn_radius\)"):
        shortest_path_to_circle(*far, "cw")
    with pytest.raises(ValueError, match="ill-conditioned"):
        shortest_paths_to_circle(np.array([far[0]]), far[1], far[2], far[3], "cw")
    with pytest.raises(RuntimeError, match="internal error"):
        shortest_path_to_circle((3.0, 4.0, 0.0), (0.0, 0.0), 1.0, 1.0, "cw")
