"""Order and circulations: the dynamic programme against brute force over permutations, the exact
search against brute force on the true cost, the heuristic's tour sane, the cost consistent."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from loiterpath.tour import Loiter, ReturnTo, cost_matrix, plan_tour, tour_lengths, tour_paths
from loiterpath.tour.circle_poses import tangent_poses
from loiterpath.tour.dp import held_karp
from loiterpath.tour.search import branch_and_bound

RHO = 50.0


def field(seed: int, n: int, directions=("either",)) -> list[Loiter]:
    rng = np.random.default_rng(seed)
    side = 700.0 * math.sqrt(n)
    return [Loiter(float(x), float(y), float(r), float(t), str(rng.choice(directions)), 100.0, f"s{i}")
            for i, (x, y, r, t) in enumerate(zip(rng.uniform(-side, side, n), rng.uniform(-side, side, n),
                                                  rng.uniform(70.0, 200.0, n), rng.integers(0, 3, n)))]


def all_tours(loiters):
    n = len(loiters)
    orders, sigmas = [], []
    for perm in itertools.permutations(range(n)):
        for sg in itertools.product(*(loiters[i].sigmas for i in perm)):
            orders.append(perm)
            sigmas.append(sg)
    return np.array(orders), np.array(sigmas)


@settings(max_examples=5, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 5), st.booleans())
def test_held_karp_equals_brute_force_on_the_matrix(seed, n, ret):
    loiters = field(seed, n, ("cw", "ccw", "either"))
    end = ReturnTo(0.0, 0.0, 80.0) if ret else None
    cm = cost_matrix((0.0, 0.0, 0.3), loiters, RHO, end, breakpoints=False)
    cost, seq = held_karp(cm)
    state = {(int(i), float(s)): k for k, (i, s) in enumerate(zip(cm.sensor, cm.sigma))}
    best = math.inf
    for order, sg in zip(*all_tours(loiters)):
        ks = [state[(int(i), float(s))] for i, s in zip(order, sg)]
        c = cm.start[ks[0]] + sum(cm.leg[a, b] for a, b in zip(ks, ks[1:])) + cm.end[ks[-1]]
        best = min(best, c)
    assert cost == pytest.approx(best, rel=1e-12)
    assert sorted(cm.sensor[seq]) == list(range(n))


@settings(max_examples=5, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 5), st.booleans())
def test_exact_search_equals_brute_force_on_the_true_cost(seed, n, ret):
    loiters = field(seed, n, ("cw", "ccw", "either"))
    end = ReturnTo(300.0, -200.0, 80.0) if ret else None
    start = (-500.0, 100.0, 1.0)
    cm = cost_matrix(start, loiters, RHO, end)
    cost, order, sigmas, proven = branch_and_bound(start, loiters, cm, RHO, end)
    orders, sg = all_tours(loiters)
    brute = tour_lengths(start, loiters, orders, sg, RHO, end)
    assert proven
    assert cost == pytest.approx(float(brute.min()), rel=1e-12)
    # the matrix optimum is a lower bound of the true one
    assert held_karp(cm)[0] + sum(lo.turns_m for lo in loiters) <= cost * (1 + 1e-12)


def test_tour_paths_chain_and_add_up():
    loiters = field(7, 6, ("cw", "ccw", "either"))
    end = ReturnTo(0.0, 0.0, 90.0)
    res = plan_tour((0.0, 0.0, 0.0), loiters, RHO, end=end, flyable=False)
    assert res.proven and res.method == "exact"
    assert sorted(res.order) == list(range(6))
    assert res.lower_bound_m <= res.length_m
    flown = tour_lengths((0.0, 0.0, 0.0), loiters, [res.order], [[1.0 if d == "ccw" else -1.0 for d in res.directions]],
                         RHO, end)[0]
    assert res.length_m == pytest.approx(float(flown), rel=1e-12)
    assert len(res.paths) == 7
    for k, v in enumerate(res.visits):
        lo = loiters[v.index]
        if lo.direction != "either":
            assert v.direction == lo.direction
        ex, ey, eth = res.paths[k].end  # each leg ends tangent on its loiter at the arrival angle
        sg = 1.0 if v.direction == "ccw" else -1.0
        want = tangent_poses(lo.x_m, lo.y_m, lo.radius_m, v.arrival_rad, sg)
        assert math.hypot(ex - want[0], ey - want[1]) < 1e-6
        assert math.cos(eth - want[2]) > 1 - 1e-9
        nxt = res.paths[k + 1].start  # the next leg starts at the departure pose
        dep = tangent_poses(lo.x_m, lo.y_m, lo.radius_m, v.departure_rad, sg)
        assert math.hypot(nxt[0] - dep[0], nxt[1] - dep[1]) < 1e-6
        assert v.extra_arc_m == 0.0 and v.departure_rad == v.arrival_rad  # r >= rho: leave at once


def test_heuristic_tour_is_a_valid_tour_not_worse_than_nearest_neighbour():
    loiters = field(3, 30)
    h = plan_tour((0.0, 0.0, 0.0), loiters, RHO, method="heuristic", time_limit_s=0.5)
    nn = plan_tour((0.0, 0.0, 0.0), loiters, RHO, method="nearest")
    assert sorted(h.order) == list(range(30)) and sorted(nn.order) == list(range(30))
    assert h.length_m <= nn.length_m * (1 + 1e-9)  # it starts from the better of several orders, nearest-neighbour included


def test_bad_input_is_refused():
    from loiterpath.errors import InputError
    with pytest.raises(InputError, match="direction"):
        Loiter(0.0, 0.0, 100.0, 1, "sideways")
    with pytest.raises(InputError, match="radius_m"):
        Loiter(0.0, 0.0, -1.0)
    with pytest.raises(InputError, match="at least one loiter"):
        plan_tour((0.0, 0.0, 0.0), [], RHO)


def test_incremental_evaluation_equals_flying_the_whole_tour():
    from loiterpath.tour.improve import _candidates, _Context, _evaluate, _Tour
    from loiterpath.tour.search import _viterbi, nearest_neighbour_order

    loiters = field(11, 25, ("cw", "ccw", "either"))
    end = ReturnTo(0.0, 0.0, 100.0)
    start = (0.0, 0.0, 0.5)
    cm = cost_matrix(start, loiters, RHO, end, breakpoints=False)
    order = nearest_neighbour_order(cm, 25)
    sig = _viterbi(cm, order)
    cur = _Tour(_Context(start, loiters, RHO, end), order, sig)
    assert cur.total == pytest.approx(float(tour_lengths(start, loiters, [order], [sig], RHO, end)[0]), rel=1e-12)
    O, S, q, z = _candidates(cur, np.array([lo.direction == "either" for lo in loiters]), None)
    pick = np.random.default_rng(0).choice(len(O), 60, replace=False)
    inc = _evaluate(cur, O[pick], S[pick], q[pick], z[pick])
    full = tour_lengths(start, loiters, O[pick], S[pick], RHO, end)
    assert np.max(np.abs(inc - full)) < 1e-5  # converged suffixes agree to well under a millimetre
    for o, s in zip(O[pick], S[pick]):  # every candidate is a tour with allowed circulations
        assert sorted(o) == list(range(25))
        assert all(sg in loiters[i].sigmas for i, sg in zip(o, s))


def test_flyable_legs_leave_loiters_late_and_keep_their_turn():
    from loiterpath.dubins.with_turn import keeps_turn
    from loiterpath.tour.cost import EXIT_LAG_RAD, SHORT_ARC_RAD

    loiters = field(7, 6, ("cw", "ccw", "either"))
    model = plan_tour((0.0, 0.0, 0.0), loiters, RHO, flyable=False)
    res = plan_tour((0.0, 0.0, 0.0), loiters, RHO, refine_s=0)  # the model's order, its legs flyable
    assert res.order == model.order and res.length_m >= model.length_m
    lagged = 0
    for k, v in enumerate(res.visits[:-1]):
        assert keeps_turn(res.paths[k + 1], v.direction) or loiters[v.index].turns == 0
        if loiters[v.index].turns == 0 or loiters[v.index].radius_m < RHO:
            continue
        sg = 1.0 if v.direction == "ccw" else -1.0
        left = math.remainder(sg * (v.departure_rad - v.arrival_rad), 2 * math.pi)
        if abs(left) < 1e-9:  # left at once (r >= rho): only into a straight or a long arc
            first = res.paths[k + 1].segments[0]
            assert first.kind == "S" or first.length / RHO >= SHORT_ARC_RAD
            continue
        lagged += 1
        assert left == pytest.approx(EXIT_LAG_RAD, abs=1e-9)
        assert v.extra_arc_m == pytest.approx(loiters[v.index].radius_m * EXIT_LAG_RAD)
    assert lagged >= 1


def _flown(start, loiters, order, sigmas, end=None, turning=None):
    from loiterpath.tour.refine import flown_length

    return flown_length(*tour_paths(start, loiters, order, sigmas, RHO, end, turning, True), loiters)


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
@example(1526, False)  # the model's optimum reversed was 4.6 % shorter flown: a descent missed it
def test_order_refined_on_the_flown_legs_against_brute_force(seed, turning):
    """The order re-optimised on the flown legs: never longer than the model's optimum flown, its
    length that of its own legs, a local optimum of its moves, and against a brute force over
    every order and circulation of 4 loiters on the flown cost: the same length (up to 6 loiters
    every tour is ranked by its model length and flown, refine.ENUMERATE_MAX)."""
    from loiterpath.tour.refine import _moves

    loiters = field(seed, 4, ("cw", "ccw", "either"))
    start = (0.0, 0.0, 0.3)
    turn = "cw" if turning else None
    model = plan_tour(start, loiters, RHO, turning=turn, refine_s=0)
    res = plan_tour(start, loiters, RHO, turning=turn, refine_s=30.0)
    sig = [1.0 if d == "ccw" else -1.0 for d in res.directions]
    assert res.length_m == pytest.approx(_flown(start, loiters, res.order, sig, turning=turn), rel=1e-12)
    assert res.length_m <= model.length_m + 1e-6
    assert res.refined_gain_m == pytest.approx(model.length_m - res.length_m, abs=1e-6)
    assert res.model_length_m == pytest.approx(model.model_length_m, rel=1e-12)
    assert (res.order, res.directions) == (model.order, model.directions) or not res.proven
    for o2, s2 in _moves(list(res.order), sig, loiters):
        assert _flown(start, loiters, o2, s2, turning=turn) >= res.length_m - 1e-6
    best = min(_flown(start, loiters, o, s, turning=turn) for o, s in zip(*all_tours(loiters)))
    assert res.length_m == pytest.approx(best, rel=1e-9)


def test_order_refined_on_the_flown_legs_shortens_a_tour():
    """A field where the model's optimum is not the best order as flown (found by a sweep of random
    fields: 7 of 12 were shorter re-optimised, by up to 4.6 %)."""
    rng = np.random.default_rng(1)
    n = int(rng.integers(4, 8))
    loiters = [Loiter(float(rng.uniform(-1500, 1500)), float(rng.uniform(-1500, 1500)),
                      float(rng.uniform(100, 200)), float(rng.choice([0, 1])), str(rng.choice(["cw", "ccw", "either"])))
               for _ in range(n)]
    start = (0.0, -2000.0, math.pi / 2)
    model = plan_tour(start, loiters, 60.0, refine_s=0)
    res = plan_tour(start, loiters, 60.0)
    assert res.refined_gain_m > 0.01 * model.length_m and not res.proven
    assert res.length_m == pytest.approx(model.length_m - res.refined_gain_m)
