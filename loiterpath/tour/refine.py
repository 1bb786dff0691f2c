"""The order re-optimised on the legs as they are flown (:func:`.cost.tour_paths` with ``flyable``).

The order is chosen on the model of :func:`.cost.tour_lengths`. Making the legs flyable (a leg
out of a loiter keeps its turn, a loiter before a short arc is left late) lengthens some tours by
3-5 %, and not evenly: on random fields of 4-7 loiters another order or circulation was shorter
as flown on 7 of 12, by up to 4.6 %. So a first-improvement local search runs on the flown length,
within a time budget: flip one circulation, move one loiter one or two places, swap two loiters.
Each candidate is the whole tour flown again (no incremental evaluation: the flyable legs chain
through every arrival), so it is for small tours. Metres, radians.
"""

from __future__ import annotations

import time
from typing import Iterator, Optional, Sequence

from .cost import ReturnTo, tour_paths
from .loiters import Loiter

#: Loiters up to which the order is refined on the flown legs (a candidate costs ~1-2 ms a loiter).
REFINE_MAX = 12
#: Default time (s) the refinement may take.
REFINE_BUDGET_S = 1.0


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


def refine_flown(start, loiters: Sequence[Loiter], order, sigmas, turn_radius_m: float,
                 end: Optional[ReturnTo] = None, turning: Optional[str] = None,
                 time_limit_s: float = REFINE_BUDGET_S):
    """Local search on the flown length from (``order``, ``sigmas``); returns (length m, order,
    sigmas, paths, visits) of the best tour found, the given one if nothing is shorter."""
    t_end = time.perf_counter() + max(0.0, float(time_limit_s))
    order, sig = [int(v) for v in order], [float(v) for v in sigmas]
    paths, visits = tour_paths(start, loiters, order, sig, turn_radius_m, end, turning, True)
    best = flown_length(paths, visits, loiters)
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
