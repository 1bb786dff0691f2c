"""Local search on the true tour cost, screened on the matrix, evaluated incrementally.

Moves: flip one loiter's circulation; move a run of 1-3 loiters (or-opt) before another position
near one of its nearest loiters, as it is or reversed (circulations flipped). Each round ranks the
candidates by their matrix cost change (cheap, vectorised), flies the best ``batch`` of them with
the true cost in lockstep, starting at the first position they change (the prefix is the current
tour's, cached) and stopping a candidate once it is back on the current tour's loiters with the
current tour's arrival (within ``CONVERGED_RAD``; the rest is then the current tour's), and takes
the best that improves. Costs in metres.
"""

from __future__ import annotations

import time
from typing import Optional, Sequence

import numpy as np

from .circle_poses import TWO_PI
from .cost import ReturnTo, tour_lengths
from .legs import legs_after_arrival, solve_from_poses
from .loiters import Loiter
from .matrix import CostMatrix

#: Arrival angles (rad) that count as the same (their legs then differ by under a millimetre).
CONVERGED_RAD = 1e-9
#: Candidate moves generated per round (each is a whole tour's order and circulations).
CANDIDATES = 4000


class _Tour:
    """The current tour with its per-position arrivals and cost prefix."""

    def __init__(self, ctx, order, sig):
        self.ctx = ctx
        self.order = np.asarray(order, dtype=np.int64)
        self.sig = np.asarray(sig, dtype=float)
        self.arr, self.prefix, self.total = ctx.fly(self.order, self.sig)


class _Context:
    def __init__(self, start, loiters, rho, end):
        self.start = np.asarray(start, dtype=float)
        self.loiters = loiters
        self.rho = float(rho)
        self.end = end
        self.cx = np.array([lo.x_m for lo in loiters])
        self.cy = np.array([lo.y_m for lo in loiters])
        self.r = np.array([lo.radius_m for lo in loiters])
        self.turns = np.array([lo.turns_m for lo in loiters])

    def leg(self, arrival, i, si, j, sj):
        legs = legs_after_arrival(arrival, self.cx[i], self.cy[i], self.r[i], si, self.cx[j], self.cy[j], self.r[j],
                                  sj, self.rho)
        s = np.mod(si * (legs.departure - arrival), TWO_PI)
        s = np.where(s > TWO_PI - 1e-9, 0.0, s)
        return self.r[i] * s + legs.length + self.turns[j], legs.arrival

    def first(self, j, sj):
        st = np.tile(self.start, (np.size(j), 1))
        length, _, arrival = solve_from_poses(st, self.cx[j], self.cy[j], self.r[j], self.rho, sj)
        return length + self.turns[j], arrival

    def end_cost(self, arrival, i, si):
        if self.end is None:
            return np.zeros(np.size(i))
        e = self.end
        best = np.full(np.size(i), np.inf)
        for sg in (1.0, -1.0):
            legs = legs_after_arrival(arrival, self.cx[i], self.cy[i], self.r[i], si, e.x_m, e.y_m, e.radius_m, sg,
                                      self.rho)
            s = np.mod(si * (legs.departure - arrival), TWO_PI)
            s = np.where(s > TWO_PI - 1e-9, 0.0, s)
            best = np.minimum(best, self.r[i] * s + legs.length)
        return best

    def fly(self, order, sig):
        n = order.size
        arr = np.empty(n)
        prefix = np.empty(n)
        c, a = self.first(order[:1], sig[:1])
        arr[0], prefix[0] = a[0], c[0]
        for k in range(1, n):
            c, a = self.leg(arr[k - 1:k], order[k - 1:k], sig[k - 1:k], order[k:k + 1], sig[k:k + 1])
            arr[k], prefix[k] = a[0], prefix[k - 1] + c[0]
        total = prefix[-1] + float(self.end_cost(arr[-1:], order[-1:], sig[-1:])[0])
        return arr, prefix, total


def _evaluate(cur: _Tour, O: np.ndarray, S: np.ndarray, q: np.ndarray, z: np.ndarray) -> np.ndarray:
    """True totals of candidates (O, S) (m, N) that differ from ``cur`` only in positions q..z."""
    ctx = cur.ctx
    m, n = O.shape
    rows = np.arange(m)
    total = np.full(m, np.nan)
    cost = np.where(q > 0, cur.prefix[np.maximum(q - 1, 0)], 0.0)
    arrival = np.where(q > 0, cur.arr[np.maximum(q - 1, 0)], 0.0)
    pos = q.copy()
    at0 = pos == 0
    if at0.any():
        c, a = ctx.first(O[at0, 0], S[at0, 0])
        cost[at0] += c
        arrival[at0] = a
        pos[at0] = 1
    active = np.ones(m, dtype=bool)

    def settle(sel):
        """Candidates at their last position (pos == n): add the end."""
        done = sel & (pos >= n)
        if done.any():
            idx = rows[done]
            total[idx] = cost[idx] + ctx.end_cost(arrival[idx], O[idx, -1], S[idx, -1])
            active[idx] = False

    # after the first position, a candidate may already match the current tour
    def converge(sel):
        p = pos[sel] - 1
        idx = rows[sel]
        same = (p > z[idx]) & (O[idx, p] == cur.order[p]) & (S[idx, p] == cur.sig[p])
        dif = np.abs(np.mod(arrival[idx] - cur.arr[p] + np.pi, TWO_PI) - np.pi)
        hit = same & (dif <= CONVERGED_RAD)
        if hit.any():
            h = idx[hit]
            total[h] = cost[h] + (cur.total - cur.prefix[p[hit]])
            active[h] = False

    settle(active.copy())
    while active.any():
        idx = rows[active]
        p = pos[idx]
        c, a = ctx.leg(arrival[idx], O[idx, p - 1], S[idx, p - 1], O[idx, p], S[idx, p])
        cost[idx] += c
        arrival[idx] = a
        pos[idx] += 1
        sel = np.zeros(m, dtype=bool)
        sel[idx] = True
        converge(sel & active)
        settle(sel & active)
    return total


def _candidates(cur: _Tour, either: np.ndarray, near: Optional[np.ndarray], max_seg: int = 3,
                starts: Optional[np.ndarray] = None):
    """(O, S, q, z) of every flip and or-opt move (m, N) whose block starts at one of ``starts``
    (positions; None: all)."""
    order, sig = cur.order, cur.sig
    n = order.size
    where = np.empty(n, dtype=np.int64)
    where[order] = np.arange(n)
    Os, Ss, qs, zs = [], [], [], []
    allowed = np.ones(n, dtype=bool) if starts is None else np.isin(np.arange(n), starts)
    for p in np.flatnonzero(either[order] & allowed):
        s2 = sig.copy()
        s2[p] = -s2[p]
        Os.append(order)
        Ss.append(s2)
        qs.append(p)
        zs.append(p)
    for seg in range(1, max_seg + 1):
        for p in range(0, n - seg + 1):
            if not allowed[p]:
                continue
            block_o = order[p:p + seg]
            block_s = sig[p:p + seg]
            rest_o = np.concatenate([order[:p], order[p + seg:]])
            rest_s = np.concatenate([sig[:p], sig[p + seg:]])
            if near is None:
                targets = np.arange(0, n - seg + 1)
            else:
                nb = near[block_o[0]]
                pos = where[nb]
                pos = np.where(pos > p, pos - seg, pos)  # positions in rest
                targets = np.unique(np.concatenate([pos, pos + 1, [0, n - seg]]))
                targets = targets[(targets >= 0) & (targets <= n - seg)]
            flip_ok = bool(np.all(either[block_o]))
            for t in targets:
                if t == p:
                    continue
                for rev in ((False, True) if flip_ok and seg > 1 else (False,)):
                    bo = block_o[::-1] if rev else block_o
                    bs = -block_s[::-1] if rev else block_s
                    Os.append(np.concatenate([rest_o[:t], bo, rest_o[t:]]))
                    Ss.append(np.concatenate([rest_s[:t], bs, rest_s[t:]]))
                    lo, hi = min(p, t), max(p, t) + seg - 1
                    qs.append(lo)
                    zs.append(hi)
    if not Os:
        return None
    return np.array(Os), np.array(Ss), np.array(qs, dtype=np.int64), np.array(zs, dtype=np.int64)


def _matrix_totals(cm: CostMatrix, state_of: dict, O: np.ndarray, S: np.ndarray) -> np.ndarray:
    n_loiters = int(cm.sensor.max()) + 1
    table = np.full((n_loiters, 2), -1, dtype=np.int64)
    for (i, sg), k in state_of.items():
        table[i, 0 if sg > 0 else 1] = k
    st = table[O, np.where(S > 0, 0, 1)]
    return cm.start[st[:, 0]] + cm.leg[st[:, :-1], st[:, 1:]].sum(axis=1) + cm.end[st[:, -1]]


def _combine(cur: _Tour, O, S, q, z, picks, gap: int = 3):
    """The current tour with every move of ``picks`` (best first) whose span [q - gap, z + gap]
    overlaps none taken before applied, or None if only one fits. Flips and or-opt moves keep the
    positions outside their span, so disjoint moves compose position by position."""
    taken = []
    for k in picks:
        lo, hi = q[k] - gap, z[k] + gap
        if all(hi < a or lo > b for a, b in taken):
            taken.append((lo, hi))
            if len(taken) == 1:
                order, sig = O[k].copy(), S[k].copy()
            else:
                order[q[k]:z[k] + 1] = O[k, q[k]:z[k] + 1]
                sig[q[k]:z[k] + 1] = S[k, q[k]:z[k] + 1]
    if len(taken) < 2:
        return None
    return order, sig


def improve(start, loiters: Sequence[Loiter], order, sigmas, turn_radius_m: float, cm: CostMatrix,
            end: Optional[ReturnTo] = None, *, neighbours: Optional[np.ndarray] = None,
            time_limit_s: float = 1.0, batch: int = 96, tries: int = 4):
    """Improve (order, sigmas) on the true cost until no screened move improves or the time is up.
    Returns (cost, order, sigmas)."""
    t_end = time.perf_counter() + time_limit_s
    ctx = _Context(start, list(loiters), turn_radius_m, end)
    cur = _Tour(ctx, order, sigmas)
    either = np.array([lo.direction == "either" for lo in loiters])
    state_of = {(int(i), float(s)): k for k, (i, s) in enumerate(zip(cm.sensor, cm.sigma))}
    n = len(loiters)
    # at most about CANDIDATES moves a round (each holds a whole tour): block starts in chunks
    chunk = n if n * (3 * 24 + 1) <= CANDIDATES else max(8, CANDIDATES // (3 * 24 + 1))
    chunk_at = 0
    idle = 0  # consecutive chunks without an improvement
    while time.perf_counter() < t_end and idle * chunk < n:
        starts = None if chunk >= n else (np.arange(chunk_at, chunk_at + chunk) % n)
        chunk_at = (chunk_at + chunk) % n
        cands = _candidates(cur, either, neighbours, starts=starts)
        if cands is None:
            idle += 1
            continue
        O, S, q, z = cands
        mat_now = _matrix_totals(cm, state_of, cur.order[None], cur.sig[None])[0]
        rank = np.argsort(_matrix_totals(cm, state_of, O, S) - mat_now, kind="stable")
        improved = False
        for k in range(tries):
            if time.perf_counter() >= t_end:
                break
            sel = rank[k * batch:(k + 1) * batch]
            if not sel.size:
                break
            vals = _evaluate(cur, O[sel], S[sel], q[sel], z[sel])
            gain = cur.total - vals
            good = np.flatnonzero(gain > 1e-6 * max(1.0, cur.total))
            if not good.size:
                continue
            good = good[np.argsort(-gain[good])]
            best = sel[good[0]]
            nxt = _Tour(ctx, O[best], S[best])
            # then the other improving moves whose spans are disjoint from those taken (a few
            # legs apart), applied together and kept only if the whole tour is shorter still
            combo = _combine(cur, O, S, q, z, sel[good])
            if combo is not None:
                trial = _Tour(ctx, *combo)
                if trial.total < nxt.total:
                    nxt = trial
            cur = nxt
            improved = True
            break
        idle = 0 if improved else idle + 1
    exact = float(tour_lengths(start, loiters, cur.order[None], cur.sig[None], turn_radius_m, end)[0])
    return exact, [int(v) for v in cur.order], [float(v) for v in cur.sig]
