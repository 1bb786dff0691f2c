"""The discretisation baseline DBM(l) (loiterpath.dubins.dbm)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loiterpath.dubins import dbm_path_to_circle, shortest_path
from loiterpath.dubins.dbm import dbm_lengths_to_circle
from reference import RATIO_REGIMES, START_REGIMES, brute_force_to_circle, c2c_length, random_suite

TAU = 2.0 * math.pi


def case_d():
    d = math.radians
    start = (math.cos(d(269.5)) + 2 * math.cos(d(179.5)), math.sin(d(269.5)) + 2 * math.sin(d(179.5)), d(89.5))
    return start, (0.0, 0.0), 1.0, 2.0


def test_paper_case_d_dbm360_misses_the_single_arc():
    start, c, r, rho = case_d()
    p = dbm_path_to_circle(start, c, r, rho, 360, "cw")
    assert p.length == pytest.approx(9.986, abs=5e-4)  # the paper's DBM(360) figure
    assert p.direction == "cw"
    # the optimum is one right arc of length pi; 0.1 degree steps happen to contain its arrival angle
    assert dbm_lengths_to_circle(start, c, r, rho, 3600, "cw")[0] == pytest.approx(math.pi, rel=1e-9)
    assert brute_force_to_circle(start, c, r, rho, "cw") == pytest.approx(math.pi, rel=1e-12)


def brute_dbm(start, c, r, rho, levels, direction):
    """DBM by definition, one c2c at a time with the independent reference solver."""
    best = math.inf
    for i in range(levels + 1):  # the paper's l + 1 angles
        a = TAU * i / levels
        for d in ("cw", "ccw") if direction == "either" else (direction,):
            th = a + (math.pi / 2 if d == "ccw" else -math.pi / 2)
            best = min(best, c2c_length(start, (c[0] + r * math.cos(a), c[1] + r * math.sin(a), th), rho))
    return best


@pytest.mark.parametrize("direction", ["cw", "ccw", "either"])
def test_vectorised_dbm_equals_definition(direction):
    rng = np.random.default_rng(11)
    n = 40
    starts = np.column_stack([rng.uniform(-30, 30, (n, 2)), rng.uniform(-4, 4, n)])
    centers = rng.uniform(-10, 10, (n, 2))
    radii = rng.uniform(1, 15, n)
    rhos = rng.uniform(1, 15, n)
    got = dbm_lengths_to_circle(starts, centers, radii, rhos, 72, direction)
    assert got.shape == (n,)
    for i in range(n):
        want = brute_dbm(tuple(starts[i]), tuple(centers[i]), radii[i], rhos[i], 72, direction)
        assert got[i] == pytest.approx(want, rel=1e-9), i


def test_chunks_and_broadcasting():
    rng = np.random.default_rng(5)
    n = 150  # several chunks at 360 levels
    starts = np.column_stack([rng.uniform(-500, 500, (n, 2)), rng.uniform(-4, 4, n)])
    all_at_once = dbm_lengths_to_circle(starts, (20.0, -30.0), 80.0, 35.0, 360, "either")
    one_by_one = [dbm_lengths_to_circle(starts[i], (20.0, -30.0), 80.0, 35.0, 360, "either")[0] for i in range(n)]
    np.testing.assert_allclose(all_at_once, one_by_one, rtol=1e-14)
    cw = dbm_lengths_to_circle(starts, (20.0, -30.0), 80.0, 35.0, 360, "cw")
    ccw = dbm_lengths_to_circle(starts, (20.0, -30.0), 80.0, 35.0, 360, "ccw")
    np.testing.assert_array_equal(all_at_once, np.minimum(cw, ccw))


@pytest.mark.parametrize("ratio", RATIO_REGIMES)
def test_dbm_bounds_the_optimum_and_refines(ratio):
    for where in START_REGIMES:
        suite = random_suite(ratio, where, 8, 314 + START_REGIMES.index(where))
        for p in suite:
            args = (p["start"], p["center"], p["radius"], p["turn_radius"])
            exact = brute_force_to_circle(*args, p["direction"])
            coarse, fine = (dbm_lengths_to_circle(*args, levels=lv, direction=p["direction"])[0] for lv in (90, 3600))
            assert fine <= coarse * (1 + 1e-12)  # the fine grid contains the coarse one
            assert fine >= exact * (1 - 1e-9), (p, exact, fine)


@pytest.mark.parametrize("direction", ["cw", "ccw", "either"])
def test_dbm_path_arrives_tangentially(direction):
    rng = np.random.default_rng(21)
    for _ in range(30):
        start = (float(rng.uniform(-1e5, 1e5)), float(rng.uniform(-1e5, 1e5)), float(rng.uniform(-4, 4)))
        c = (start[0] + float(rng.uniform(-400, 400)), start[1] + float(rng.uniform(-400, 400)))
        r, rho = float(rng.uniform(20, 200)), float(rng.uniform(20, 200))
        p = dbm_path_to_circle(start, c, r, rho, 180, direction)
        assert p.length == pytest.approx(dbm_lengths_to_circle(start, c, r, rho, 180, direction)[0], rel=1e-12)
        assert p.direction in (("cw", "ccw") if direction == "either" else (direction,))
        x, y, th = p.end
        assert abs(math.hypot(x - c[0], y - c[1]) - r) < 1e-9 * (r + rho)
        ang = math.atan2(y - c[1], x - c[0])
        k = round(ang / (TAU / 180))
        assert abs(ang - k * TAU / 180) < 1e-9  # one of the sampled arrival angles
        tangent = ang + (math.pi / 2 if p.direction == "ccw" else -math.pi / 2)
        assert abs(math.remainder(th - tangent, TAU)) < 1e-9
        goal = (c[0] + r * math.cos(ang), c[1] + r * math.sin(ang), tangent)
        assert p.length == pytest.approx(shortest_path(start, goal, rho).length, rel=1e-9)


def test_single_level():
    p = dbm_path_to_circle((0.0, 0.0, 0.0), (10.0, 0.0), 2.0, 1.0, levels=1, direction="ccw")
    x, y, th = p.end
    assert (x, y) == pytest.approx((12.0, 0.0), abs=1e-9)
    assert math.remainder(th - math.pi / 2, TAU) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"levels": 0}, "levels"),
        ({"levels": 2.5}, "levels"),
        ({"levels": True}, "levels"),
        ({"direction": "up"}, "direction"),
        ({"radius": 0.0}, "radius"),
        ({"turn_radius": -1.0}, "turn_radius"),
        ({"center": (1.0, math.nan)}, "center"),
        ({"start": (1.0, 2.0)}, "start"),
    ],
)
def test_bad_input_names_the_argument(kwargs, name):
    args = {"start": (0.0, 0.0, 0.0), "center": (5.0, 5.0), "radius": 2.0, "turn_radius": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        dbm_path_to_circle(**args)


def test_batch_bad_input():
    with pytest.raises(ValueError, match="radii"):
        dbm_lengths_to_circle(np.zeros((2, 3)), (1.0, 1.0), [1.0, -1.0], 1.0)
    with pytest.raises(ValueError, match="turn_radii"):
        dbm_lengths_to_circle(np.zeros((2, 3)), (1.0, 1.0), 1.0, [1.0, 0.0])
    with pytest.raises(ValueError, match="centers"):
        dbm_lengths_to_circle(np.zeros((2, 3)), np.zeros((3, 2)), 1.0, 1.0)
    with pytest.raises(ValueError, match="starts"):
        dbm_lengths_to_circle(np.zeros((2, 4)), (1.0, 1.0), 1.0, 1.0)


def test_dbm_kernel_agrees_with_c2c_lengths():
    """DBM's reduced kernel and the c2c batch kernel give the same minimum over the table."""
    from loiterpath.dubins.c2c import c2c_lengths

    rng = np.random.default_rng(8)
    for _ in range(20):
        start = np.array([rng.uniform(-1e4, 1e4), rng.uniform(-1e4, 1e4), rng.uniform(-4, 4)])
        c = start[:2] + rng.uniform(-300, 300, 2)
        r, rho = rng.uniform(5, 200), rng.uniform(5, 200)
        a = TAU * np.arange(120) / 120
        goals = np.vstack([np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a), a + sgn * math.pi / 2])
                           for sgn in (-1.0, 1.0)])
        lens, _, _ = c2c_lengths(np.broadcast_to(start, goals.shape), goals, rho)
        got = dbm_lengths_to_circle(start, c, r, rho, 120, "either")[0]
        assert got == pytest.approx(lens.min(), rel=1e-12)
