"""Benchmark: a 100-item mission uploaded through a fault-injecting relay, per fault cell.

For every cell of :data:`loiterpath.testing.faults.CELLS` (loss 0-30 %, duplication 5 %, reordering,
a 3 s outage started when half the items are sent) it runs ``--runs`` seeded uploads (home + 99
waypoints, verified by download) to the embedded simulator and prints the success rate, the median
and worst wall time, and how the failures failed. A run "succeeds" when the client reports a verified
upload AND the simulator's stored mission (read directly) equals the one sent. A reported success
with a wrong mission, a non-OperationError exception or a hang is flagged and makes the exit status 1.

Run: .venv/bin/python benchmarks/bench_faults.py [--runs 5] [--jobs 4] [--speedup 1] [--cell "loss 20%"]

``--speedup`` scales the simulator's clock and with it the vehicle's mission-protocol timers
(re-request 1 s, cancel 8 s, as ArduPlane); 1 (the default) is real ArduPlane timing.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

from loiterpath.testing.faults import CELLS, MUST_SUCCEED, RunResult, run_upload

TARGET = "100 % success up to 20 % loss (and with duplication, reordering, a 3 s outage)"


def _one(args: tuple[str, int, float]) -> RunResult:
    cell, seed, speedup = args
    r = run_upload(cell, seed, speedup=speedup)
    if r.error is not None:               # exceptions may not pickle cleanly: keep their words only
        r.error = RuntimeError(f"{type(r.error).__name__}: {r.error}")
    return r


def _failure_kind(r: RunResult) -> str:
    """e.g. "Timeout in verify (stored = sent)": the error class, the phase, what the vehicle holds."""
    text = str(r.error or "")
    name = text.split(":")[0] if r.error is not None else r.outcome
    phase = "verify" if "could not be verified" in text else "upload"
    return f"{name} in {phase} (stored {'=' if r.stored_matches else '!='} sent)"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5, help="seeded runs per cell (default 5)")
    p.add_argument("--jobs", type=int, default=4, help="runs in parallel, one process each (default 4)")
    p.add_argument("--speedup", type=float, default=1.0, help="simulator speedup (default 1: real timing)")
    p.add_argument("--cell", action="append", choices=list(CELLS), help="only this cell (repeatable)")
    p.add_argument("--verbose", action="store_true", help="print every run")
    a = p.parse_args(argv)
    cells = a.cell or list(CELLS)
    jobs = [(c, seed, a.speedup) for c in cells for seed in range(1, a.runs + 1)]
    t0 = time.monotonic()
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        results = list(pool.map(_one, jobs))
    by_cell: dict[str, list[RunResult]] = {c: [] for c in cells}
    for r in results:
        by_cell[r.cell].append(r)
        if a.verbose:
            print(r.describe())
    print(f"100-item mission (home + 99 waypoints), {a.runs} seeded run(s) per cell, simulator speedup "
          f"{a.speedup:g}, {a.jobs} in parallel; verified = client says verified AND the simulator's "
          f"store equals the mission sent")
    head = f"| {'cell':<22} | {'success':>8} | {'median s':>8} | {'max s':>6} | failures"
    print(head)
    print(f"|{'-' * 24}|{'-' * 10}|{'-' * 10}|{'-' * 8}|{'-' * 30}")
    bad = False
    missed = False
    for c in cells:
        rs = by_cell[c]
        ok = [r for r in rs if r.ok]
        times = [r.elapsed_s for r in rs]
        fails = Counter(_failure_kind(r) for r in rs if not r.ok)
        flagged = [r for r in rs if r.outcome in ("WRONG", "CRASH", "HANG")]
        bad |= bool(flagged)
        if c in MUST_SUCCEED and len(ok) < len(rs):
            missed = True
        fail_txt = ", ".join(f"{n}x {k}" for k, n in sorted(fails.items())) or "-"
        print(f"| {c:<22} | {100.0 * len(ok) / len(rs):>7.0f}% | {statistics.median(times):>8.1f} | "
              f"{max(times):>6.1f} | {fail_txt}")
        for r in flagged:
            print(f"  !! {r.describe()}")
    print(f"total {time.monotonic() - t0:.0f} s; target: {TARGET}: {'MISSED' if missed else 'met'}; "
          f"wrong successes / crashes / hangs: {'YES' if bad else 'none'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
