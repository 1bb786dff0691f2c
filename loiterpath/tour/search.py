"""Order and circulations: exact branch and bound on the true cost (small tours), a registry TSP
solver plus local search on the true cost (large ones).

Exact: depth-first branch and bound over partial tours flown with the true, consecutive-leg cost
(:mod:`.cost`), bounded below by the Held-Karp completion bound on the cost matrix (every matrix
entry is a lower bound of its leg), so the tour returned is the optimum of the true cost. Heuristic:
OR-Tools' routing solver (guided local search, time-limited) on the loiter-level matrix, the
circulations by a Viterbi pass on the matrix, then or-opt moves and circulation flips accepted on
the true cost. Costs in metres.
"""

from __future__ import annotations

import logging
import time
from typing import Optional, Sequence

import numpy as np

from .cost import ReturnTo, tour_lengths
from .dp import completion_bounds, held_karp
from .legs import legs_after_arrival, solve_from_poses
from .loiters import Loiter
from .matrix import CostMatrix
from .circle_poses import TWO_PI

log = logging.getLogger(__name__)

#: Leg solves after which the exact search stops and returns its best (flagged not proven).
EXACT_NODE_LIMIT = 2_000_000


def branch_and_bound(start, loiters: Sequence[Loiter], cm: CostMatrix, turn_radius_m: float,
                     end: Optional[ReturnTo] = None, *, node_limit: int = EXACT_NODE_LIMIT):
    """(cost m, order, sigmas, proven): the optimum of the true tour cost over orders and
    circulations; ``proven`` False if ``node_limit`` leg solves ran out first."""
    n = len(loiters)
    rho = float(turn_radius_m)
    cx = np.array([lo.x_m for lo in loiters])
    cy = np.array([lo.y_m for lo in loiters])
    r = np.array([lo.radius_m for lo in loiters])
    turns_m = np.array([lo.turns_m for lo in loiters])
    h = completion_bounds(cm)
    bit = 1 << cm.sensor
    full = (1 << n) - 1
    _, seq = held_karp(cm)
    order0 = cm.sensor[seq]
    sig0 = cm.sigma[seq]
    best = float(tour_lengths(start, loiters, order0[None], sig0[None], rho, end)[0])
    best_tour = (list(map(int, order0)), list(map(float, sig0)))
    solves = 0
    # root: the first leg from the start pose, to every state
    S = cm.sensor.shape[0]
    st = np.tile(np.asarray(start, dtype=float), (S, 1))
    length, _, arrival = solve_from_poses(st, cx[cm.sensor], cy[cm.sensor], r[cm.sensor], rho, cm.sigma)
    solves += S
    stack = []
    g0 = length + turns_m[cm.sensor]
    for a in np.argsort(-(g0 + h[full ^ bit, np.arange(S)])):
        stack.append((int(bit[a]), int(a), float(arrival[a]), float(g0[a]), [int(a)]))
    rest_turns = float(turns_m.sum())
    while stack:
        mask, a, alpha, g, path = stack.pop()
        remaining = full ^ mask
        turns_left = rest_turns - float(turns_m[[cm.sensor[s] for s in path]].sum())
        if g + h[remaining, a] + turns_left >= best - 1e-9:
            continue
        if remaining == 0:
            if end is not None:
                order = np.array([cm.sensor[s] for s in path])
                total = float(tour_lengths(start, loiters, order[None], cm.sigma[path][None], rho, end)[0])
            else:
                total = g
            if total < best - 1e-9:
                best = total
                best_tour = ([int(cm.sensor[s]) for s in path], [float(cm.sigma[s]) for s in path])
            continue
        if solves > node_limit:
            return best, best_tour[0], best_tour[1], False
        bs = np.flatnonzero((bit & remaining) != 0)
        i = cm.sensor[a]
        legs = legs_after_arrival(alpha, cx[i], cy[i], r[i], cm.sigma[a], cx[cm.sensor[bs]], cy[cm.sensor[bs]],
                                  r[cm.sensor[bs]], cm.sigma[bs], rho)
        solves += bs.size
        s = np.mod(cm.sigma[a] * (legs.departure - alpha), TWO_PI)
        s = np.where(s > TWO_PI - 1e-9, 0.0, s)
        gb = g + r[i] * s + legs.length + turns_m[cm.sensor[bs]]
        bound = gb + h[remaining ^ bit[bs], bs] + turns_left - turns_m[cm.sensor[bs]]
        for k in np.argsort(-bound):  # the most promising child is popped first
            if bound[k] < best - 1e-9:
                b = int(bs[k])
                stack.append((mask | int(bit[b]), b, float(legs.arrival[k]), float(gb[k]), path + [b]))
    return best, best_tour[0], best_tour[1], True


def _viterbi(cm: CostMatrix, order: Sequence[int]) -> list[float]:
    """Circulations for a fixed loiter order minimising the matrix cost (exact for the matrix)."""
    states = [np.flatnonzero(cm.sensor == i) for i in order]
    cost = cm.start[states[0]].copy()
    back = []
    for k in range(1, len(order)):
        vals = cost[:, None] + cm.leg[np.ix_(states[k - 1], states[k])]
        back.append(np.argmin(vals, axis=0))
        cost = vals.min(axis=0)
    cost = cost + cm.end[states[-1]]
    j = int(np.argmin(cost))
    picks = [j]
    for bk in reversed(back):
        j = int(bk[j])
        picks.append(j)
    picks.reverse()
    return [float(cm.sigma[states[k][p]]) for k, p in enumerate(picks)]


def loiter_matrix(cm: CostMatrix, n: int):
    """Loiter-level matrix (n, n), start (n,) and end (n,) costs: the best over circulations."""
    M = np.full((n, n), np.inf)
    np.minimum.at(M, (cm.sensor[:, None].repeat(cm.sensor.size, 1), cm.sensor[None, :].repeat(cm.sensor.size, 0)), cm.leg)
    start = np.full(n, np.inf)
    np.minimum.at(start, cm.sensor, cm.start)
    end = np.full(n, np.inf)
    np.minimum.at(end, cm.sensor, cm.end)
    return M, start, end


def routing_order(M: np.ndarray, start: np.ndarray, end: np.ndarray, time_limit_s: float) -> Optional[list[int]]:
    """An open tour from the start through every loiter to the end, by OR-Tools' routing solver
    on the (asymmetric) matrix; node 0 is the start/end depot. Costs rounded to centimetres. None
    if it finds no route in time."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n = M.shape[0]
    full = np.zeros((n + 1, n + 1))
    full[0, 1:] = start
    full[1:, 0] = end
    full[1:, 1:] = np.where(np.isfinite(M), M, 1e9)
    np.fill_diagonal(full, 0.0)
    ints = np.rint(full * 100.0).astype(np.int64).tolist()
    manager = pywrapcp.RoutingIndexManager(n + 1, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    cb = routing.RegisterTransitMatrix(ints)
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    prm = pywrapcp.DefaultRoutingSearchParameters()
    prm.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    prm.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    prm.time_limit.FromMilliseconds(max(100, int(time_limit_s * 1000)))
    sol = routing.SolveWithParameters(prm)
    if sol is None:  # no first solution within the time (a loaded machine): the greedy one instead
        prm.time_limit.FromMilliseconds(max(1000, int(time_limit_s * 4000)))
        prm.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GREEDY_DESCENT
        sol = routing.SolveWithParameters(prm)
    if sol is None:
        return None
    order = []
    idx = routing.Start(0)
    while not routing.IsEnd(idx):
        node = manager.IndexToNode(idx)
        if node:
            order.append(node - 1)
        idx = sol.Value(routing.NextVar(idx))
    return order


def nearest_neighbour_order(cm: CostMatrix, n: int) -> list[int]:
    """Greedy order on the loiter-level matrix (a baseline, and the fallback without OR-Tools)."""
    M, start, _ = loiter_matrix(cm, n)
    order = [int(np.argmin(start))]
    seen = np.zeros(n, dtype=bool)
    seen[order[0]] = True
    while len(order) < n:
        row = np.where(seen, np.inf, M[order[-1]])
        nxt = int(np.argmin(row))
        seen[nxt] = True
        order.append(nxt)
    return order
