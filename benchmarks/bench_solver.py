"""Reproduce the paper's Table 1 (Chen 2020, "Computational cost") side by side in one run.

For each column of the table (distance d_m from the start to the circle centre: >= 4 rho, 3 rho,
2 rho, rho, < rho) it draws random problems the way the paper does (start heading, start bearing,
turn radius and circle radius uniform; d_m fixed at the multiple of rho, or uniform in [4, 10] rho
and [0, 1) rho for the open-ended columns), then times on the SAME problems, interleaved, repeated
(best of the repeats is kept, so background load only slows things down, never speeds them up):

* ``scalar``: :func:`loiterpath.dubins.shortest_path_to_circle`, one call per problem;
* ``batch``: :func:`loiterpath.dubins.shortest_paths_to_circle`, one call for all problems;
* ``DBM(360)``: :func:`loiterpath.dubins.dbm.dbm_lengths_to_circle`, vectorised over arrival
  angles and problems on the same six-word kernel as the config-to-config solver.

All with direction "either" (the paper's DBM tries both circulations). Times are per problem.
The process is pinned to one CPU unless ``--no-pin``. Also checked: no analytic length exceeds
the DBM(360) one (the DBM is an upper bound of the optimum).

    .venv/bin/python benchmarks/bench_solver.py [--quick] [--no-pin] [--seed N]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from loiterpath.dubins.dbm import dbm_lengths_to_circle

from loiterpath.dubins import shortest_path_to_circle, shortest_paths_to_circle
from loiterpath.dubins._scalar import BACKEND

# Paper, Table 1 (MATLAB, i7-8550U @ 1.8 GHz): seconds per problem.
PAPER_ANALYTIC = (1.15e-4, 1.34e-4, 1.39e-4, 1.31e-4, 1.48e-4)
PAPER_DBM = (0.2386, 0.2276, 0.2808, 0.2836, 0.2920)
COLUMNS = (">= 4rho", "= 3rho", "= 2rho", "= rho", "< rho")


def problems(column: int, n: int, rng: np.random.Generator):
    """``n`` random problems for one table column: starts (n, 3), centres (n, 2), r (n,), rho (n,)."""
    rho = rng.uniform(10.0, 200.0, n)
    r = rng.uniform(10.0, 300.0, n)
    if column == 0:
        dm = rho * rng.uniform(4.0, 10.0, n)
    elif column == 4:
        dm = rho * rng.uniform(0.0, 1.0, n)
    else:
        dm = rho * (4 - column)
    bearing = rng.uniform(0.0, 2 * math.pi, n)
    centers = rng.uniform(-1e4, 1e4, (n, 2))
    starts = np.column_stack(
        [centers[:, 0] + dm * np.cos(bearing), centers[:, 1] + dm * np.sin(bearing), rng.uniform(-math.pi, math.pi, n)]
    )
    return starts, centers, r, rho


CLOCK = time.perf_counter  # --cpu: time.process_time (this process's CPU time, less load-sensitive)


def best_time(fn, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t = CLOCK()
        fn()
        best = min(best, CLOCK() - t)
    return best


def fmt_us(seconds: float) -> str:
    us = seconds * 1e6
    return f"{us:9.2f}" if us < 1000 else f"{us:9.0f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer problems and repeats (a few seconds)")
    ap.add_argument("--no-pin", action="store_true", help="do not pin the process to one CPU")
    ap.add_argument("--seed", type=int, default=2020)
    ap.add_argument("--cpu", action="store_true", help="time with process CPU time instead of wall clock")
    ap.add_argument("--large", type=int, default=100000, metavar="N",
                    help="also time one batch call of N problems (all columns mixed; 0: skip)")
    args = ap.parse_args(argv)
    global CLOCK
    CLOCK = time.process_time if args.cpu else time.perf_counter

    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        pinned = f"pinned to CPU {cpu}"
    else:
        pinned = "not pinned"
    n_scalar, n_batch, n_dbm, repeats = (300, 2000, 100, 2) if args.quick else (2000, 20000, 400, 5)
    rng = np.random.default_rng(args.seed)

    print(f"loiterpath solver benchmark ({pinned}; load average {os.getloadavg()[0]:.2f}; "
          f"numpy {np.__version__}; python {sys.version.split()[0]})")
    print(f"circle solver backend: {BACKEND}")
    print(f"problems per column: scalar {n_scalar}, batch {n_batch}, DBM(360) {n_dbm}; best of {repeats} "
          f"interleaved repeats; direction 'either'; times in microseconds per problem "
          f"({'CPU' if args.cpu else 'wall-clock'} time)\n")
    head = (f"{'d_m':>8} | {'scalar':>9} {'batch':>9} {'DBM(360)':>9} | {'DBM/batch':>9} {'DBM/scalar':>10} | "
            f"{'paper analytic':>14} {'paper DBM(360)':>14} {'paper ratio':>11} | {'DBM > exact':>11}")
    print(head)
    print("-" * len(head))
    rows = []
    for col, name in enumerate(COLUMNS):
        starts, centers, r, rho = problems(col, n_batch, rng)
        lists = [(tuple(starts[i]), tuple(centers[i]), float(r[i]), float(rho[i])) for i in range(n_scalar)]
        sub = slice(0, n_dbm)

        def run_scalar():
            for s, c, rr, rh in lists:
                shortest_path_to_circle(s, c, rr, rh, "either")

        def run_batch():
            shortest_paths_to_circle(starts, centers, r, rho, "either")

        def run_dbm():
            dbm_lengths_to_circle(starts[sub], centers[sub], r[sub], rho[sub], 360, "either")

        t_s = t_b = t_d = math.inf
        for _ in range(repeats):  # interleaved: every method sees the same machine state
            t_s = min(t_s, best_time(run_scalar, 1) / n_scalar)
            t_b = min(t_b, best_time(run_batch, 1) / n_batch)
            t_d = min(t_d, best_time(run_dbm, 1) / n_dbm)
        exact = shortest_paths_to_circle(starts[sub], centers[sub], r[sub], rho[sub], "either").length
        dbm = dbm_lengths_to_circle(starts[sub], centers[sub], r[sub], rho[sub], 360, "either")
        worse = int(np.sum(exact > dbm * (1 + 1e-9)))
        excess = np.median((dbm - exact) / exact)
        rows.append((name, t_s, t_b, t_d, excess))
        print(f"{name:>8} | {fmt_us(t_s)} {fmt_us(t_b)} {fmt_us(t_d)} | {t_d / t_b:9.0f} {t_d / t_s:10.1f} | "
              f"{fmt_us(PAPER_ANALYTIC[col]):>14} {fmt_us(PAPER_DBM[col]):>14} {PAPER_DBM[col] / PAPER_ANALYTIC[col]:11.0f} | "
              f"{worse:>4}/{n_dbm:<6}")
    print()
    print("median relative excess of DBM(360) over the exact length: "
          + ", ".join(f"{name.strip()}: {ex:.1e}" for name, _, _, _, ex in rows))
    tb = np.mean([row[2] for row in rows])
    ts = np.mean([row[1] for row in rows])
    ratio_b = np.mean([row[3] / row[2] for row in rows])
    ratio_s = np.mean([row[3] / row[1] for row in rows])
    td = np.mean([row[3] for row in rows])
    print(f"DBM(360) evaluates 2 x 360 arrival poses per problem: {td / 720 * 1e9:.0f} ns per config-to-config "
          f"solution (six words each)")
    if args.large:
        parts = [problems(col, -(-args.large // len(COLUMNS)), rng) for col in range(len(COLUMNS))]
        big = [np.concatenate([p[k] for p in parts])[:args.large] for k in range(4)]
        t_big = best_time(lambda: shortest_paths_to_circle(*big, "either"), max(1, repeats // 2)) / args.large
        print(f"batch, one call of N = {args.large} (the five columns mixed): {t_big * 1e6:.2f} us/problem")
    print(f"targets: batch ~1 us/problem (measured {tb * 1e6:.2f}), DBM/batch >= 700 (measured {ratio_b:.0f}); "
          f"scalar ~20 us (measured {ts * 1e6:.1f}), DBM/scalar >= 35 (measured {ratio_s:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
