"""The scalar solver's fast path (pruned evaluation, :mod:`loiterpath.dubins._scalar`) against the
full walk of the plan (no pruning), bit for bit; its compiled kernel (numba, when installed) against
the interpreted one; and DubinsPath's lazily integrated junction poses."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath.dubins import DubinsPath, Segment, shortest_path_to_circle, shortest_paths_to_circle
from loiterpath.dubins import _scalar, batch, circle
from loiterpath.dubins.path import advance
from reference import RATIO_REGIMES, START_REGIMES, random_suite

DIRECTIONS = ("cw", "ccw", "either")


def _both(start, center, r, rho, direction):
    """(fast path, full walk) on plain floats; the fast path may decline (None)."""
    args = (*map(float, start), *map(float, center), float(r), float(rho), direction)
    return _scalar.first_pick(*args), circle._solve_reference(*args)


def _assert_same(start, center, r, rho):
    for direction in DIRECTIONS:
        fast, full = _both(start, center, r, rho, direction)
        assert fast is None or fast == full, (start, center, r, rho, direction, fast, full)
        # bit for bit, including the sign of zeros
        if fast is not None:
            assert [math.copysign(1.0, v) for v in fast[2]] == [math.copysign(1.0, v) for v in full[2]]


@pytest.mark.parametrize("ratio", RATIO_REGIMES)
@pytest.mark.parametrize("where", START_REGIMES)
def test_fast_path_equals_full_walk_in_every_regime(ratio, where):
    for p in random_suite(ratio, where, 150, 99 + 11 * RATIO_REGIMES.index(ratio) + START_REGIMES.index(where)):
        _assert_same(p["start"], p["center"], p["radius"], p["turn_radius"])


@settings(max_examples=400, deadline=None, derandomize=True)
@given(
    d=st.one_of(st.floats(0.0, 12.0), st.sampled_from([0.0, 1.0, 2.0, 3.0, 4.0])),
    bearing=st.floats(-4.0, 4.0),
    theta=st.one_of(st.floats(-7.0, 7.0), st.sampled_from([0.0, math.pi / 2, math.pi, -math.pi / 2])),
    r=st.one_of(st.floats(0.05, 5.0), st.just(1.0)),
    rho=st.one_of(st.floats(0.05, 5.0), st.just(1.0), st.just(0.5)),
    cx=st.one_of(st.just(0.0), st.floats(-1e5, 1e5)),
)
def test_fast_path_equals_full_walk_fuzzed(d, bearing, theta, r, rho, cx):
    """d in units of rho: on the circle, at its tangencies, inside and far out."""
    start = (cx + d * rho * math.cos(bearing), -0.5 * cx + d * rho * math.sin(bearing), theta)
    _assert_same(start, (cx, -0.5 * cx), r, rho)


@pytest.mark.parametrize("start,r,rho", [
    ((-5.0, 0.0, 1.5 * math.pi), 1.0, 1.0),    # cw and ccw tie exactly (mirror symmetry)
    ((0.0, -5.0, 0.0), 1.0, 1.0),              # heading along the symmetry axis's normal
    ((3.0, 0.0, math.pi / 2), 3.0, 1.0),       # on the circle, tangent: the empty path
    ((3.0, 0.0, -math.pi / 2), 3.0, 1.0),      # on the circle, tangent the other way
    ((0.0, 0.0, 0.3), 2.0, 1.0),               # at the centre: all arrival points alike
    ((0.0, 0.0, 0.3), 1.0, 1.0),
    ((2.0, 0.0, math.pi / 2), 1.0, 1.0),       # a single arc / CC / CSC with a zero straight tie
    ((-0.2, -0.5, math.pi / 2), 1.0, 1.0),     # CCC (paper case A)
    ((4.0, 0.0, math.pi), 1.0, 1.0),           # aimed at the centre
])
def test_fast_path_on_ties_and_degenerate_cases(start, r, rho):
    _assert_same(start, (0.0, 0.0), r, rho)
    for k in range(1, 6):  # nudged by a few ulps and by more: near-ties on both sides
        for e in (1e-15, 1e-13, 1e-11, 1e-9):
            _assert_same((start[0] + k * e, start[1] - e, start[2] + e), (0.0, 0.0), r, rho)


def test_fast_path_declines_when_its_pick_does_not_verify(monkeypatch):
    """If the first pick fails verification the kernel declines (first_pick returns None; the
    caller then runs the full walk, which tries the next candidates). Shown on the interpreted
    kernel, whose verification can be patched (the compiled one has it compiled in)."""
    args = (3.0, 4.0, 0.0, 0.0, 0.0, 1.0, 1.0)
    kernel = _scalar.interpreted
    tables = _scalar.PY_TABLES["cw"]
    assert kernel(*args, *tables)[0] >= 0
    monkeypatch.setattr(_scalar, "_verify", lambda *a: False)
    assert kernel(*args, *tables) == (_scalar.DECLINED, 0.0, 0.0, 0.0)
    monkeypatch.setattr(_scalar, "_entry", kernel)
    monkeypatch.setattr(_scalar, "TABLES", _scalar.PY_TABLES)
    assert _scalar.first_pick(*args, "cw") is None


def _declining(kernel, declined):
    """``kernel`` (a solve-like entry) declining where ``declined(x0)`` holds."""
    def entry(x0, *rest):
        return (_scalar.DECLINED, 0.0, 0.0, 0.0) if declined(x0) else kernel(x0, *rest)
    return entry


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_callers_fall_back_when_the_kernel_declines(monkeypatch, direction):
    """A declined problem goes through the full walk (scalar) or the numpy solver (batch), with the
    same results as when it does not decline."""
    rng = np.random.default_rng(11)
    n = 300
    starts = np.column_stack([rng.uniform(-400, 400, n), rng.uniform(-400, 400, n), rng.uniform(-7, 7, n)])
    centers = rng.uniform(-50, 50, (n, 2))
    r, rho = rng.uniform(5, 200, n), rng.uniform(5, 200, n)
    want = shortest_paths_to_circle(starts, centers, r, rho, direction)
    singles = [shortest_path_to_circle(starts[i], centers[i], r[i], rho[i], direction) for i in range(40)]
    odd = set(starts[::3, 0].tolist())  # every third row declines
    monkeypatch.setattr(_scalar, "_entry", _declining(_scalar._entry, lambda x0: x0 in odd))
    if _scalar.JIT:
        rows = _scalar.solve_rows.py_func  # the interpreted loop calls the patched entry
        monkeypatch.setattr(_scalar, "solve_rows", rows)
        monkeypatch.setattr(_scalar, "_solve_into", _declining(_scalar._solve_into, lambda x0: x0 in odd))
    got = shortest_paths_to_circle(starts, centers, r, rho, direction)
    for field in ("length", "word", "segment_lengths", "direction"):
        assert np.array_equal(getattr(got, field), getattr(want, field)), field
    for i in range(40):
        assert shortest_path_to_circle(starts[i], centers[i], r[i], rho[i], direction) == singles[i]


def test_kernel_slots_match_the_batch_layout():
    """The kernel's plan slots are the batch solver's candidate slots (same sigma and codes)."""
    for direction in DIRECTIONS:
        _, codes, sigmas, _, _ = batch._LAYOUTS[direction]
        assert _scalar.SLOTS[direction] == tuple((float(s), tuple(int(c) for c in cs))
                                                 for s, cs in zip(sigmas, codes))


@pytest.mark.parametrize("start,center,r,rho", [
    ((3e-70, 4e-70, 0.1), (0.0, 0.0), 1e-70, 2e-70),       # radii below the compiled range
    ((3e60, 4e60, 0.1), (1e60, 0.0), 2e60, 1e60),          # magnitudes above it
    ((3.0, 4.0, 0.1), (0.0, 0.0), 1e-65, 1.0),
])
def test_out_of_range_problems_run_interpreted(start, center, r, rho):
    """Outside the compiled kernel's range the interpreted kernel (scalar) and numpy (batch) run,
    so the results (or errors) are those of the interpreted code."""
    args = (*start, *center, r, rho)
    assert not _scalar._in_range(start[0], start[1], center[0], center[1], r, rho)
    if _scalar.JIT:
        assert _scalar._checked(*args, *_scalar.TABLES["either"])[0] == _scalar.OUT_OF_RANGE
    for direction in DIRECTIONS:
        try:
            want = circle._solve_reference(*args, direction)
        except (ValueError, RuntimeError, ZeroDivisionError, OverflowError) as exc:
            with pytest.raises(type(exc)):
                shortest_path_to_circle(start, center, r, rho, direction)
            continue
        fast = _scalar.first_pick(*args, direction)
        assert fast is None or fast == want
        path = shortest_path_to_circle(start, center, r, rho, direction)
        assert path.direction == ("ccw" if want[0] > 0 else "cw")


# ------------------------------------------------------------------ compiled == interpreted


def _kernels_agree(problems) -> int:
    """Asserts the compiled and interpreted kernels agree bit for bit (sign of zeros included) on
    ``problems`` ((x0, y0, th0, cx, cy, r, rho) tuples), per direction; returns how many picks."""
    compiled, interpreted = _scalar.solve, _scalar.interpreted
    picks = 0
    for direction in DIRECTIONS:
        arrays, tuples = _scalar.TABLES[direction], _scalar.PY_TABLES[direction]
        for p in problems:
            a = compiled(*p, *arrays)
            b = interpreted(*p, *tuples)
            assert a == b, (p, direction, a, b)
            assert [math.copysign(1.0, v) for v in a[1:]] == [math.copysign(1.0, v) for v in b[1:]]
            picks += a[0] >= 0
    return picks


@pytest.mark.skipif(not _scalar.JIT, reason="numba not installed (or LOITERPATH_NO_JIT set)")
@pytest.mark.parametrize("where", START_REGIMES)
def test_compiled_kernel_equals_interpreted(where):
    problems = []
    for ratio in RATIO_REGIMES:
        for p in random_suite(ratio, where, 120, 500 + 7 * RATIO_REGIMES.index(ratio) + START_REGIMES.index(where)):
            problems.append((*map(float, p["start"]), *map(float, p["center"]), float(p["radius"]),
                             float(p["turn_radius"])))
    rng = np.random.default_rng(START_REGIMES.index(where))
    for _ in range(400):  # near tangencies and coincident circles, in units of rho
        rho = float(10.0 ** rng.uniform(-3, 4))
        r = rho * float(rng.choice([0.5, 1.0, 2.0, rng.uniform(0.05, 5.0)]))
        d = rho * float(rng.choice([0.0, 1.0, 2.0, 3.0, 4.0, rng.uniform(0.0, 12.0)]))
        b = float(rng.uniform(-4, 4))
        th = float(rng.choice([0.0, math.pi / 2, math.pi, rng.uniform(-7, 7)]))
        cx, cy = (0.0, 0.0) if rng.random() < 0.5 else (float(rng.uniform(-1e5, 1e5)), 3.0)
        problems.append((cx + d * math.cos(b), cy + d * math.sin(b), th, cx, cy, r, rho))
    assert _kernels_agree(problems) > 0.9 * 3 * len(problems)


@pytest.mark.skipif(not _scalar.JIT, reason="numba not installed (or LOITERPATH_NO_JIT set)")
def test_compiled_kernel_equals_interpreted_on_the_degenerate_cases():
    base = [((-5.0, 0.0, 1.5 * math.pi), 1.0, 1.0), ((3.0, 0.0, math.pi / 2), 3.0, 1.0),
            ((0.0, 0.0, 0.3), 2.0, 1.0), ((0.0, 0.0, 0.3), 1.0, 1.0), ((2.0, 0.0, math.pi / 2), 1.0, 1.0),
            ((-0.2, -0.5, math.pi / 2), 1.0, 1.0), ((4.0, 0.0, math.pi), 1.0, 1.0)]
    problems = []
    for (x, y, th), r, rho in base:
        for k in range(0, 6):
            for e in (0.0, 1e-15, 1e-13, 1e-11, 1e-9):
                problems.append((x + k * e, y - e, th + e, 0.0, 0.0, r, rho))
    _kernels_agree(problems)


# ------------------------------------------------------------------ lazy junction poses


def _eager_poses(path: DubinsPath) -> tuple:
    pose = path.start
    out = [pose]
    for s in path.segments:
        pose = advance(pose, s.kind, s.length, path.turn_radius)
        out.append(pose)
    return tuple(out)


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_lazy_poses_equal_eager_integration(direction):
    rng = np.random.default_rng(7)
    for _ in range(100):
        start = (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)), float(rng.uniform(-7, 7)))
        p = shortest_path_to_circle(start, (1.0, 2.0), float(rng.uniform(1, 30)), float(rng.uniform(1, 30)), direction)
        assert "_poses" not in vars(p)  # not integrated until asked for
        eager = _eager_poses(p)
        assert p.junctions == eager and p.end == eager[-1]
        assert "_poses" in vars(p) and p.junctions is p.junctions  # cached
        built = DubinsPath(start=p.start, segments=p.segments, turn_radius=p.turn_radius, direction=p.direction)
        assert built == p and hash(built) == hash(p) and repr(built) == repr(p)
        assert built.arc_centers() == p.arc_centers()
        assert np.array_equal(built.pose_at([0.0, p.length / 3, p.length]), p.pose_at([0.0, p.length / 3, p.length]))


def test_lazy_poses_first_access_from_any_accessor():
    segs = (Segment("L", 1.0), Segment("S", 2.0), Segment("R", 0.5))
    for first in ("end", "junctions", "arc_centers", "pose_at", "sample", "_poses"):
        p = DubinsPath(start=(1.0, 2.0, 0.3), segments=segs, turn_radius=2.0)
        if first == "arc_centers":
            p.arc_centers()
        elif first == "pose_at":
            p.pose_at(1.0)
        elif first == "sample":
            p.sample(0.5)
        else:
            getattr(p, first)
        assert p.junctions == _eager_poses(p)


def test_lazy_poses_keep_dataclass_semantics():
    p = shortest_path_to_circle((10.0, -3.0, 1.0), (0.0, 0.0), 2.0, 1.5)
    q = shortest_path_to_circle((10.0, -3.0, 1.0), (0.0, 0.0), 2.0, 1.5)
    _ = q.end
    assert p == q and hash(p) == hash(q) and repr(p) == repr(q)  # _poses: compare=False, repr=False
    assert "_poses" in [f.name for f in dataclasses.fields(DubinsPath)]
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.turn_radius = 3.0
    with pytest.raises(AttributeError):
        p.no_such_attribute
    for clone in (pickle.loads(pickle.dumps(p)), copy.copy(p), copy.deepcopy(p),
                  pickle.loads(pickle.dumps(q)), copy.deepcopy(q)):
        assert clone == p and clone.junctions == _eager_poses(p) and clone.end == q.end
    assert dataclasses.replace(p, direction="cw").junctions == _eager_poses(p)
    assert dataclasses.asdict(p)["_poses"] == _eager_poses(p)
