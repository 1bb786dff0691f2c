"""Tour planning: time for 100 and 1,000 loiters, and tour length against two baselines.

Run: ``.venv/bin/python benchmarks/bench_tour.py [--quick]`` (one core: ``taskset -c 0`` in front).
Fields: loiters uniform in a square of 700 m x sqrt(N) a side, radii 70-200 m, 0-2 turns, direction
"either", 50 m turns, start at the centre heading east (seeded). Targets (issue 16): matrix + order
under 1 s for 100 loiters and 30 s for 1,000; shorter than (a) the nearest-neighbour order and
(b) the Euclidean TSP order of the loiter centres, both flown with the exact legs; up to 12 loiters
the exact optimum. Baselines' circulations: the best on the cost matrix for their order (Viterbi).
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from loiterpath.tour import Loiter, cost_matrix, plan_tour, tour_lengths
from loiterpath.tour.search import _viterbi, nearest_neighbour_order, routing_order

RHO = 50.0
START = (0.0, 0.0, 0.0)


def field(n: int, seed: int) -> list[Loiter]:
    rng = np.random.default_rng(seed)
    side = 350.0 * math.sqrt(n)
    return [Loiter(float(x), float(y), float(r), float(t), "either", 100.0)
            for x, y, r, t in zip(rng.uniform(-side, side, n), rng.uniform(-side, side, n),
                                  rng.uniform(70.0, 200.0, n), rng.integers(0, 3, n))]


def euclidean_order(loiters, time_limit_s: float) -> list[int]:
    c = np.array([[lo.x_m, lo.y_m] for lo in loiters])
    D = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    start = np.hypot(c[:, 0] - START[0], c[:, 1] - START[1])
    return routing_order(D, start, np.zeros(len(loiters)), time_limit_s)


def timing(n: int, seed: int) -> tuple[float, float, float]:
    loiters = field(n, seed)
    t0 = time.process_time()
    # the optimiser on its model (flyable legs: the lag and the kept turns, cost ~2 ms a leg, are
    # the same for every order)
    res = plan_tour(START, loiters, RHO, flyable=False)
    total = time.process_time() - t0
    t1 = time.process_time()
    cost_matrix(START, loiters, RHO, neighbours=10, breakpoints=False)
    return total, time.process_time() - t1, res.length_m


def quality(n: int, seed: int):
    loiters = field(n, seed)
    res = plan_tour(START, loiters, RHO, flyable=False)  # compared with orders on the same model
    cm = cost_matrix(START, loiters, RHO, neighbours=None if n <= 30 else 10, breakpoints=False)
    nn = nearest_neighbour_order(cm, n)
    eu = euclidean_order(loiters, 0.5)
    out = {"ours": res.length_m, "method": res.method, "proven": res.proven}
    for name, order in (("nn", nn), ("euclid", eu)):
        out[name] = float(tour_lengths(START, loiters, [order], [_viterbi(cm, order)], RHO)[0])
    if n <= 12:
        heur = plan_tour(START, loiters, RHO, method="heuristic", flyable=False)
        out["heuristic"] = heur.length_m
        out["lower_bound"] = res.lower_bound_m
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the 1,000-loiter timing")
    args = ap.parse_args()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"cores available to this process: {cores}; CPU time (process_time), after a warm-up plan "
          "(imports, the compiled kernel)")
    plan_tour(START, field(20, 0), RHO)
    print("\n| loiters | matrix (k=10 exact) s | matrix + order s | target s | tour m |")
    print("|---|---|---|---|---|")
    for n, target in ((100, 1.0), (1000, 30.0)):
        if n == 1000 and args.quick:
            continue
        total, mat, length = timing(n, 1)
        print(f"| {n} | {mat:.2f} | {total:.2f} | {target:g} | {length:,.0f} |", flush=True)
    print("\n| loiters | seed | ours m | method | nearest-neighbour m | margin | Euclidean TSP m | margin | "
          "heuristic m (<= 12) | matrix lower bound m |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in (8, 10, 12, 30, 100):
        for seed in (1, 2, 3):
            q = quality(n, seed)
            m_nn = 100.0 * (q["nn"] - q["ours"]) / q["nn"]
            m_eu = 100.0 * (q["euclid"] - q["ours"]) / q["euclid"]
            meth = q["method"] + (" (proven optimum)" if q["proven"] else "")
            extra = (f"{q['heuristic']:,.1f} | {q['lower_bound']:,.1f}" if "heuristic" in q else "- | -")
            print(f"| {n} | {seed} | {q['ours']:,.1f} | {meth} | {q['nn']:,.1f} | {m_nn:.1f} % | "
                  f"{q['euclid']:,.1f} | {m_eu:.1f} % | {extra} |", flush=True)


if __name__ == "__main__":
    main()
