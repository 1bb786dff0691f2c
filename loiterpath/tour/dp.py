"""Exact dynamic programmes over subsets (Held-Karp) on a :class:`.matrix.CostMatrix`.

States are (loiter, circulation); a tour visits each loiter once, in one of its states. Costs in
metres. Exponential in the number of loiters: meant for up to about 12.
"""

from __future__ import annotations

import numpy as np

from .matrix import CostMatrix

#: Loiters above which the dynamic programmes refuse to run (2^N subsets).
MAX_LOITERS = 14


def _check(cm: CostMatrix) -> int:
    n = int(cm.sensor.max()) + 1 if cm.sensor.size else 0
    if n > MAX_LOITERS:
        raise ValueError(f"the exact dynamic programme takes at most {MAX_LOITERS} loiters, got {n}")
    return n


def held_karp(cm: CostMatrix) -> tuple[float, list[int]]:
    """The cheapest tour on the matrix: (cost m, states in order), start row to end column."""
    n = _check(cm)
    S = cm.sensor.shape[0]
    bit = 1 << cm.sensor
    full = (1 << n) - 1
    dp = np.full((1 << n, S), np.inf)
    dp[bit, np.arange(S)] = cm.start
    parent = np.full((1 << n, S), -1, dtype=np.int64)
    for mask in range(1, full + 1):
        row = dp[mask]
        if not np.isfinite(row).any():
            continue
        vals = row[:, None] + cm.leg  # from a (in mask) to b
        best_a = np.argmin(vals, axis=0)
        best = vals[best_a, np.arange(S)]
        free = (bit & mask) == 0
        for b in np.flatnonzero(free & np.isfinite(best)):
            m2 = mask | int(bit[b])
            if best[b] < dp[m2, b]:
                dp[m2, b] = best[b]
                parent[m2, b] = best_a[b]
    total = dp[full] + cm.end
    last = int(np.argmin(total))
    cost = float(total[last])
    seq = [last]
    mask = full
    while parent[mask, seq[-1]] >= 0:
        a = int(parent[mask, seq[-1]])
        mask ^= int(bit[seq[-1]])
        seq.append(a)
    return cost, seq[::-1]


def completion_bounds(cm: CostMatrix) -> np.ndarray:
    """h (2^N, S): the cheapest matrix cost from state a through every loiter of mask (a's loiter
    not in it) and the end column; a lower bound of the true remaining legs."""
    n = _check(cm)
    S = cm.sensor.shape[0]
    bit = 1 << cm.sensor
    h = np.full((1 << n, S), np.inf)
    h[0] = cm.end
    for mask in range(1, 1 << n):
        inside = (bit & mask) != 0
        bs = np.flatnonzero(inside)
        vals = cm.leg[:, bs] + h[mask ^ bit[bs], bs][None, :]
        res = vals.min(axis=1)
        res[inside] = np.inf
        h[mask] = res
    return h
