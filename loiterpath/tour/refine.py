"""The order re-optimised on the legs as they are flown (:func:`.cost.tour_paths` with ``flyable``).

The order is chosen on the model of :func:`.cost.tour_lengths`. Making the legs flyable (a leg
out of a loiter keeps its turn, a loiter before a short arc is left late) lengthens some tours by
3-5 %, and not evenly: on random fields of 4-7 loiters another order or circulation was shorter
as flown on 7 of 12, by up to 4.6 %. So a first-improvement local search runs on the flown length,
within a time budget: flip one circulation, move one loiter one or two places, swap two loiters.
Each candidate is the whole tour flown again (no incremental evaluation: the flyable legs chain
through every arrival), so it is for small tours. Metres, radians.

Up to :data:`ENUMERATE_MAX` loiters it is a search, not a descent: every order and circulation
ranked by its model length (vectorised), each flown in that order until the model lengths exceed
the best flown length by :data:`MODEL_SLACK_M`. A flown tour is almost never shorter than its model
(leaving late and keeping turns only add), but it can be by a few metres where the late departure
moves the next arrival (at most 12 m over 8,000 tours of 4 loiters), hence the slack.
"""

from __future__ import annotations

import itertools
import time
from typing import Iterator, Optional, Sequence

import numpy as np

from .cost import ReturnTo, tour_lengths, tour_paths
from .loiters import Loiter

#: Loiters up to which the order is refined on the flown legs (a candidate costs ~1-2 ms a loiter).
REFINE_MAX = 12
#: Default time (s) the refinement may take.
REFINE_BUDGET_S = 1.0
#: Loiters up to which every tour is ranked by its model length (6: 46,080 tours, 0.3 s).
ENUMERATE_MAX = 6
#: How far (m) a tour's model length may exceed the best flown length and it is still flown.
MODEL_SLACK_M = 50.0


def flown_length(paths, visits, loiters: Sequence[Loiter]) -> float:
    """Length (m) of a tour from its legs and visits: legs + turns + arcs flown on the circles."""
    return (sum(p.length for p in paths) + sum(lo.turns_m for lo in loiters)
            + sum(v.extra_arc_m for v in visits))


def _moves(order: list[int], sig: list[float], loiters: Sequence[Loiter]) -> Iterator[tuple[list[int], list[float]]]:
    """Candidate (order, circulations) near the current one, cheapest kinds first."""
    n = len(order)
    for k in range(n):
        if len(loiters[order[k]].sigmas) == 2:
            s2 = list(sig)
            s2[k] = -s2[k]
            yield list(order), s2
    for shift in (1, 2):
        for a in range(n):
            b = a + shift
            if b >= n:
                break
            for src, dst in ((a, b), (b, a)):  # move the loiter at src to dst
                o2, s2 = list(order), list(sig)
                o2.insert(dst, o2.pop(src))
                s2.insert(dst, s2.pop(src))
                yield o2, s2
    for a in range(n):
        for b in range(a + 3, n):
            o2, s2 = list(order), list(sig)
            o2[a], o2[b] = o2[b], o2[a]
            s2[a], s2[b] = s2[b], s2[a]
            yield o2, s2


def _all_tours(loiters: Sequence[Loiter]):
    orders, sigmas = [], []
    for perm in itertools.permutations(range(len(loiters))):
        for sg in itertools.product(*(loiters[i].sigmas for i in perm)):
            orders.append(perm)
            sigmas.append(sg)
    return np.array(orders, dtype=np.int64), np.array(sigmas, dtype=float)


def _ranked_search(start, loiters, turn_radius_m, end, turning, t_end, best):
    """(length, order, sigmas, paths, visits) of the shortest flown tour among those ranked by model
    length (module docstring), or None if none beats ``best`` (m) before ``t_end``."""
    orders, sigmas = _all_tours(loiters)
    model = tour_lengths(start, loiters, orders, sigmas, turn_radius_m, end)
    found = None
    for i in np.argsort(model, kind="stable"):
        if model[i] > best + MODEL_SLACK_M or time.perf_counter() >= t_end:
            break
        o, sg = [int(v) for v in orders[i]], [float(v) for v in sigmas[i]]
        p, v = tour_paths(start, loiters, o, sg, turn_radius_m, end, turning, True)
        length = flown_length(p, v, loiters)
        if length < best - 1e-6:
            best, found = length, (length, o, sg, p, v)
    return found


def refine_flown(start, loiters: Sequence[Loiter], order, sigmas, turn_radius_m: float,
                 end: Optional[ReturnTo] = None, turning: Optional[str] = None,
                 time_limit_s: float = REFINE_BUDGET_S):
    """Local search on the flown length from (``order``, ``sigmas``); returns (length m, order,
    sigmas, paths, visits) of the best tour found, the given one if nothing is shorter."""
    t_end = time.perf_counter() + max(0.0, float(time_limit_s))
    order, sig = [int(v) for v in order], [float(v) for v in sigmas]
    paths, visits = tour_paths(start, loiters, order, sig, turn_radius_m, end, turning, True)
    best = flown_length(paths, visits, loiters)
    if len(loiters) <= ENUMERATE_MAX:
        found = _ranked_search(start, loiters, turn_radius_m, end, turning, t_end, best)
        if found is not None:
            best, order, sig, paths, visits = found
    improved = True
    while improved and time.perf_counter() < t_end:
        improved = False
        for o2, s2 in _moves(order, sig, loiters):
            if time.perf_counter() >= t_end:
                break
            p2, v2 = tour_paths(start, loiters, o2, s2, turn_radius_m, end, turning, True)
            length = flown_length(p2, v2, loiters)
            if length < best - 1e-6:
                best, order, sig, paths, visits = length, o2, s2, p2, v2
                improved = True
                break
    return best, order, sig, paths, visits
