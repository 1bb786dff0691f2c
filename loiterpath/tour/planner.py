"""``plan_tour``: the order, circulations and legs of a tour over loiters, in the local frame.

Up to :data:`EXACT_MAX` loiters the order is the optimum of the true cost (branch and bound with a
Held-Karp bound, :mod:`.search`); above, OR-Tools on the cost matrix (exact entries for the
``neighbours`` nearest loiters), then local search on the true cost. Metres, radians.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Optional, Sequence

from ..errors import InputError
from .cost import ReturnTo, Visit, tour_lengths, tour_paths
from .loiters import Loiter
from .matrix import cost_matrix
from .refine import REFINE_BUDGET_S, REFINE_MAX, flown_length, refine_flown
from .search import branch_and_bound, loiter_matrix, nearest_neighbour_order, routing_order, _viterbi

#: Loiters up to which the order is solved exactly.
EXACT_MAX = 12
#: Exact matrix entries per loiter above EXACT_MAX (its nearest loiters).
NEIGHBOURS = 10


@dataclass(frozen=True)
class TourResult:
    """A planned tour: ``order`` (loiter indices), ``directions`` ("cw"/"ccw" each), ``length_m``
    (true cost: legs + turns + extra arcs), ``paths`` (legs as DubinsPath, the first from the
    start, the last to the return circle if any), ``visits``, ``lower_bound_m`` (the matrix optimum
    where computed, else None), ``method`` and ``proven`` (the order is the true optimum);
    ``model_length_m`` the optimiser's order on its model (legs not made flyable);
    ``refined_gain_m`` how much shorter, as flown, the order re-optimised on the flown legs is than
    the optimiser's order flown (:mod:`.refine`; ``proven`` is then False)."""

    order: tuple[int, ...]
    directions: tuple[str, ...]
    length_m: float
    paths: tuple
    visits: tuple[Visit, ...]
    method: str
    proven: bool
    lower_bound_m: Optional[float] = None
    plan_time_s: float = 0.0
    model_length_m: Optional[float] = None  # the optimiser's order on the model (flyable=False)
    refined_gain_m: float = 0.0


def default_budget_s(n: int) -> float:
    """Planning time (s) the heuristic takes for ``n`` loiters: 0.7 s up to 100, then 20 ms more
    per loiter, at most 25 s (the issue's targets: 1 s for 100, 30 s for 1,000)."""
    return min(25.0, 0.7 + 0.02 * max(0, n - 100))


def _centre_order(start, loiters, end, time_limit_s: float) -> list[int]:
    """OR-Tools' open tour over the loiter centres by straight-line distance."""
    import numpy as np

    c = np.array([[lo.x_m, lo.y_m] for lo in loiters])
    D = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    st = np.hypot(c[:, 0] - start[0], c[:, 1] - start[1])
    en = np.zeros(len(loiters)) if end is None else np.hypot(c[:, 0] - end.x_m, c[:, 1] - end.y_m)
    return routing_order(D, st, en, time_limit_s)


def plan_tour(start: Sequence[float], loiters: Sequence[Loiter], turn_radius_m: float, *,
              end: Optional[ReturnTo] = None, method: str = "auto", time_limit_s: Optional[float] = None,
              neighbours: int = NEIGHBOURS, turning: Optional[str] = None, flyable: bool = True,
              refine_s: Optional[float] = None) -> TourResult:
    """Plan the tour from the ``start`` pose (x, y, theta rad) over ``loiters`` at ``turn_radius_m``;
    ``end`` None holds at the last loiter, a :class:`ReturnTo` flies to that circle. ``method``:
    "auto", "exact" (at most 14 loiters), "heuristic" or "nearest" (a baseline). ``time_limit_s``:
    the heuristic's budget from the start of planning (None: :func:`default_budget_s`). ``turning``
    "cw"/"ccw": the aircraft turns that way at the start; the order is chosen as if it did not,
    then the first leg keeps the turn (:func:`.cost.tour_paths`; ``proven`` then False). The order is
    optimal (``proven``) for the model of :func:`.cost.tour_lengths`; the legs returned are flown as
    an autopilot can fly them (``flyable``, see :func:`.cost.tour_paths`), which ``length_m`` counts;
    up to :data:`.refine.REFINE_MAX` loiters the order is then re-optimised on those legs for
    ``refine_s`` seconds (None: :data:`.refine.REFINE_BUDGET_S`; 0: not at all)."""
    t0 = time.perf_counter()
    loiters = list(loiters)
    if not loiters:
        raise InputError("a tour needs at least one loiter")
    if not (isinstance(turn_radius_m, (int, float)) and math.isfinite(turn_radius_m) and turn_radius_m > 0):
        raise InputError(f"turn_radius_m must be > 0, got {turn_radius_m!r}")
    if len(start) != 3 or not all(math.isfinite(float(v)) for v in start):
        raise InputError(f"start must be (x, y, theta), got {start!r}")
    if method not in ("auto", "exact", "heuristic", "nearest"):
        raise InputError(f"method must be auto, exact, heuristic or nearest, got {method!r}")
    n = len(loiters)
    if method == "auto":
        method = "exact" if n <= EXACT_MAX else "heuristic"
    rho = float(turn_radius_m)
    lower = None
    if method == "exact":
        cm = cost_matrix(start, loiters, rho, end)
        cost, order, sigmas, proven = branch_and_bound(start, loiters, cm, rho, end)
        from .dp import held_karp
        lower = held_karp(cm)[0] + sum(lo.turns_m for lo in loiters)
    else:
        cm = cost_matrix(start, loiters, rho, end, neighbours=None if n <= neighbours + 1 else neighbours,
                         breakpoints=False)
        if method == "nearest":
            order = nearest_neighbour_order(cm, n)
            sigmas = _viterbi(cm, order)
            cost = float(tour_lengths(start, loiters, [order], [sigmas], rho, end)[0])
        else:
            budget = default_budget_s(n) if time_limit_s is None else float(time_limit_s)
            M, st, en = loiter_matrix(cm, n)
            starts = [nearest_neighbour_order(cm, n)]
            # OR-Tools' share of the budget: large tours gain more from its better start
            share = 0.2 if n <= 200 else 0.4
            try:
                starts.append(routing_order(M, st, en, share * budget))
                # the order of the centres (a different view of the same field: the matrix's
                # estimated entries can mislead the solver where the true legs are short)
                starts.append(_centre_order(start, loiters, end, 0.5 * share * budget))
            except ImportError:  # OR-Tools not installed: the greedy order, then the local search
                pass
            starts = [o for o in starts if o is not None]
            sigs = [_viterbi(cm, o) for o in starts]
            # the best start on the true cost goes into the local search
            vals = tour_lengths(start, loiters, starts, sigs, rho, end)
            k = int(vals.argmin())
            order, sigmas = starts[k], sigs[k]
            from .improve import improve
            from .matrix import gap_between_circles
            import numpy as np

            g = gap_between_circles(loiters)
            np.fill_diagonal(g, np.inf)
            near = np.argsort(g, axis=1)[:, :neighbours] if n > neighbours + 1 else None
            cost, order, sigmas = improve(start, loiters, order, sigmas, rho, cm, end, neighbours=near,
                                          time_limit_s=max(0.05, budget - (time.perf_counter() - t0)))
        proven = False
    paths, visits = tour_paths(start, loiters, order, sigmas, rho, end, turning, flyable)
    model_order = (list(order), list(sigmas))
    gain = 0.0
    refine_budget = REFINE_BUDGET_S if refine_s is None else float(refine_s)
    if flyable and 1 < n <= REFINE_MAX and refine_budget > 0.0 and method != "nearest":
        flown = flown_length(paths, visits, loiters)
        best, o2, s2, p2, v2 = refine_flown(start, loiters, order, sigmas, rho, end, turning, refine_budget)
        if best < flown - 1e-6:
            gain, order, sigmas, paths, visits = flown - best, o2, s2, p2, v2
            proven = False  # the flown tour is shorter in another order than the model's optimum
    if turning is not None and proven:
        from ..dubins import shortest_path_to_circle
        from ..dubins.with_turn import keeps_turn

        lo = loiters[order[0]]
        free = shortest_path_to_circle(tuple(map(float, start)), (lo.x_m, lo.y_m), lo.radius_m, rho,
                                       "ccw" if sigmas[0] > 0 else "cw")
        proven = keeps_turn(free, turning)  # else the first leg is no longer the proven one
    length = flown_length(paths, visits, loiters)
    name = {1.0: "ccw", -1.0: "cw"}
    model = (float(tour_lengths(start, loiters, [model_order[0]], [model_order[1]], rho, end)[0]) if flyable
             else float(length))
    return TourResult(order=tuple(order), directions=tuple(name[s] for s in sigmas), length_m=float(length),
                      paths=paths, visits=visits, method=method, proven=bool(proven), lower_bound_m=lower,
                      plan_time_s=time.perf_counter() - t0, model_length_m=model, refined_gain_m=float(gain))
