"""Vectorised exact solver: shortest Dubins paths from many poses to many circles at once.

Same closed-form candidates as :func:`loiterpath.dubins.shortest_path_to_circle` (the formulas live
once in :mod:`._families`), evaluated with numpy over all problems; results agree with the scalar
solver bit for bit. With numba installed (:mod:`._jit`, :data:`._scalar.JIT`) the rows run through
the scalar solver's compiled kernel instead (:func:`._scalar.solve_rows`), with the same results;
the rows it declines (a first pick that does not verify; never seen) go through numpy. Frame:
local, x east, y north, metres; headings radians from +x, CCW.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _families as fam
from . import _inputs, _scalar
from .path import DubinsPath, Segment

_SIGMAS = {"ccw": (1.0,), "cw": (-1.0,), "either": (1.0, -1.0)}
_PLANS = {key: fam.plan(s) for key, s in _SIGMAS.items()}
#: Rows per chunk (problems are split into equal chunks no longer than this): large enough that
#: the per-chunk Python overhead is small, small enough that the (candidates x rows) lengths fit.
_CHUNK = 32768
#: Word of each code triple c0*16 + c1*4 + c2 (codes 0 none, 1 L, 2 R, 3 S), after compaction.
_WORDS = np.array(
    ["".join(fam.CODE_KIND[(i >> sh) & 3] for sh in (4, 2, 0)) for i in range(64)], dtype="<U3"
)
_SIGN = np.array(fam.CODE_SIGN)
#: "cw", "ccw" by sigma > 0.
_DIRECTION_NAMES = np.array(["cw", "ccw"])


@dataclass(frozen=True)
class BatchPaths:
    """Shortest paths of a batch: ``length`` (N,) m, ``word`` (N,) str, ``segment_lengths`` (N, 3) m
    in flight order (zero-padded), ``direction`` (N,) "cw"/"ccw"; ``starts`` (N, 3) and
    ``turn_radii`` (N,) to rebuild each path with :meth:`path`. Arrays are read-only."""

    length: np.ndarray
    word: np.ndarray
    segment_lengths: np.ndarray
    direction: np.ndarray
    starts: np.ndarray
    turn_radii: np.ndarray

    def __len__(self) -> int:
        return int(self.length.shape[0])

    def path(self, i: int) -> DubinsPath:
        """The i-th path as a :class:`DubinsPath`."""
        word = str(self.word[i])
        segs = tuple(Segment(k, float(ln)) for k, ln in zip(word, self.segment_lengths[i]))
        return DubinsPath(start=tuple(float(v) for v in self.starts[i]), segments=segs,
                          turn_radius=float(self.turn_radii[i]), direction=str(self.direction[i]))


def _layout(direction):
    """Fixed candidate slots of a plan: per family (name, params, first slot, outputs), and the
    slots' codes (M, 3), sigmas (M,) and turn signs (M, 3), with the first CCC slot."""
    fams, codes, sigmas = [], [], []
    first_ccc = None
    for name, params, outputs in _PLANS[direction]:
        if name == "ccc" and first_ccc is None:
            first_ccc = len(codes)
        fams.append((name, params, len(codes), [i for i, _, _ in outputs]))
        for _, code, sigma in outputs:
            codes.append(code)
            sigmas.append(sigma)
    code_arr = np.array(codes, dtype=np.int64)
    return fams, code_arr, np.array(sigmas), _SIGN[code_arr], first_ccc


_LAYOUTS = {key: _layout(key) for key in _SIGMAS}


def _first_within(L, thr):
    """Per column, the first row of ``L`` (M, n) that is <= ``thr`` (n,): np.argmax(L <= thr,
    axis=0), as a scan over rows (contiguous, several times faster than the strided argmax)."""
    if L.shape[1] < 2048:  # few columns: the scan's per-row overhead is not worth it
        return np.argmax(L <= thr, axis=0)
    M = L.shape[0]
    j = np.zeros(L.shape[1], dtype=np.int64)
    hit = np.empty(L.shape[1], dtype=bool)
    for k in range(M - 1, 0, -1):
        np.less_equal(L[k], thr, out=hit)
        np.copyto(j, k, where=hit)
    return j


def _segments(store, j, cols):
    """Segment lengths (3, m) of slot ``j[i]`` at chunk row ``cols[i]``, gathered from the slots'
    candidates as stored (each on its sorted rows, or on all rows)."""
    out = np.empty((3, j.shape[0]))
    order = np.argsort(j, kind="stable")
    ends = np.cumsum(np.bincount(j, minlength=len(store))).tolist()
    start = 0
    for k, end in enumerate(ends):
        if end == start:
            continue
        sel = order[start:end]
        start = end
        rows, a1, a2, a3 = store[k]
        pos = cols[sel] if rows is None else np.searchsorted(rows, cols[sel])
        for q, a in enumerate((a1, a2, a3)):
            out[q, sel] = a[pos] if np.ndim(a) else a
    return out


def _solve_chunk(x0, y0, th0, cx, cy, r, rho, direction):
    """(sigma, codes (n, 3), segment lengths (n, 3)) for one chunk of problems.

    Every candidate has a fixed slot (plan order) in the lengths L (M, n), inf where it does not
    exist; a family evaluated on a subset of the rows fills only those. Segment lengths are kept as
    the families returned them and gathered for the chosen slots only (a slot at inf is never
    chosen). Families that no row needs are skipped, CCC included (pruned where a candidate no
    longer than pi*rho is known)."""
    ops = fam.VECTOR
    n = x0.shape[0]
    px = x0 - cx
    py = y0 - cy
    hx = np.cos(th0)
    hy = np.sin(th0)
    scale, tol, vtol, htol, hslope = fam.tolerances(ops, x0, y0, cx, cy, px, py, r, rho)
    ctx = fam.context(ops, px, py, hx, hy, r, rho, tol)
    fams, code_arr, sig_arr, kinds_arr, first_ccc = _LAYOUTS[direction]
    M = code_arr.shape[0]
    L = np.full((M, n), np.inf)
    store = [None] * M  # per slot: (rows or None for all, seg1, seg2, seg3) as the family gave them
    best = None
    for name, params, slot, picks in fams:
        if name in ("arc", "cc", "ccc"):
            need = fam.family_needed(name, params, ctx[("c1", params[0])][2], r, rho, tol)
            if name == "ccc":
                if best is None:
                    best = L[:first_ccc].min(axis=0)
                need &= best > fam.ccc_floor(rho)
            idx = np.flatnonzero(need)
            if not idx.size:
                continue  # no row has this family: its slots stay inf
            if idx.size == n:
                found = fam.evaluate(ops, name, params, ctx)
                idx = None
            else:
                c1 = ctx[("c1", params[0])]
                sub = {"hx": ctx["hx"][idx], "hy": ctx["hy"][idx], "r": r[idx], "rho": rho[idx],
                       "tol": tol[idx], ("c1", params[0]): (c1[0][idx], c1[1][idx], c1[2][idx])}
                found = fam.evaluate(ops, name, params, sub)
        else:
            found = fam.evaluate(ops, name, params, ctx)
            idx = None
        for k, i in enumerate(picks):
            cand = found[i]
            j = slot + k
            rows = idx
            if isinstance(cand, fam.Rows):  # known on a subset of the evaluated rows
                rows = cand.idx if idx is None else idx[cand.idx]
                if not rows.size:
                    continue
            if rows is None:
                L[j] = cand[0]
            else:
                L[j, rows] = cand[0]
            store[j] = (rows, cand[1], cand[2], cand[3])
    chosen = np.zeros(n, dtype=np.int64)
    todo = None  # None: all rows (no copy on the first, usually only, round)
    L0 = None
    for relax in fam.VERIFY_RELAX:  # a relaxed second pass only where nothing verified (never seen)
        if relax != fam.VERIFY_RELAX[0] and L0 is not None:
            L[:, todo] = L0[:, todo]
        exhausted = []
        while todo is None or todo.size:
            Lt = L if todo is None else L[:, todo]
            lmin = Lt.min(axis=0)
            done = ~np.isfinite(lmin)
            if done.any():
                if todo is None:
                    todo = np.arange(n)
                exhausted.append(todo[done])
                todo = todo[~done]
                Lt = Lt[:, ~done]
                lmin = lmin[~done]
                if not todo.size:
                    break
            rows = slice(None) if todo is None else todo
            thr = lmin + fam.TIE_REL * (lmin + scale[rows])
            j = _first_within(Lt, thr)
            m = j.shape[0]
            sg = _segments(store, j, np.arange(n) if todo is None else todo)
            x, y, th = fam.integrate(ops, px[rows], py[rows], th0[rows], rho[rows], kinds_arr[j].T, sg)
            htol_j = htol[rows] + hslope[rows] * Lt[j, np.arange(m)]
            good = fam.verify(ops, x, y, th, r[rows], sig_arr[j], relax * vtol[rows], relax * htol_j)
            if todo is None:
                todo = np.arange(n)
            chosen[todo[good]] = j[good]
            bad = ~good
            if bad.any():
                if L0 is None:
                    L0 = L.copy()
                L[j[bad], todo[bad]] = np.inf
            todo = todo[bad]
        todo = np.concatenate(exhausted) if exhausted else todo
    if todo.size:
        raise fam.unverified(float(np.max(scale[todo] / np.minimum(r[todo], rho[todo]))))
    return sig_arr[chosen], code_arr[chosen], _segments(store, chosen, np.arange(n)).T


def _solve_numpy(cols: tuple, direction: str, sigma: np.ndarray, codes: np.ndarray, seg: np.ndarray,
                 rows: np.ndarray | None = None) -> None:
    """Fill ``sigma`` (n,), ``codes`` (n, 3) and ``seg`` (n, 3) (m) with :func:`_solve_chunk` on the
    problems ``cols`` (x0, y0, th0, cx, cy, r, rho, each (n,)), on ``rows`` only (sorted indices)
    if given. Chunks are those of the whole batch, so an unverified problem raises the same error
    whichever rows are solved here."""
    n = cols[0].shape[0]
    step = -(-n // max(1, -(-n // _CHUNK)))  # equal chunks of at most _CHUNK rows
    for lo in range(0, n, max(step, 1)):
        hi = min(n, lo + step)
        if rows is None:
            sel = slice(lo, hi)
        else:
            a, b = np.searchsorted(rows, (lo, hi))
            if a == b:
                continue
            sel = rows[a:b]
        sigma[sel], codes[sel], seg[sel] = _solve_chunk(*(c[sel] for c in cols), direction)


def _compact(codes: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``codes`` (n, 3) and ``seg`` (n, 3) without their zero-length pieces, flight order kept,
    zero-padded (what :func:`._scalar.solve_rows` does row by row)."""
    keep = (codes > 0) & (seg > 0.0)
    order = np.argsort(~keep, axis=1, kind="stable")
    seg = np.take_along_axis(np.where(keep, seg, 0.0), order, axis=1)
    codes = np.take_along_axis(np.where(keep, codes, 0), order, axis=1)
    return codes, seg


def shortest_paths_to_circle(starts, centers, radii, turn_radii, direction: str = "either") -> BatchPaths:
    """Shortest paths from ``starts`` (N, 3) of x, y, theta to circles ``centers`` ((N, 2) or (2,)),
    ``radii`` ((N,) or scalar, m), flown at ``turn_radii`` ((N,) or scalar, m), arriving tangent
    circulating ``direction`` ("cw", "ccw" or "either", for all problems).

    Raises ValueError (naming the argument) on bad input.
    """
    st = _inputs.batch("starts", starts, 3)
    n = st.shape[0]
    ce = _inputs.batch("centers", centers, 2, n)
    r = _inputs.batch("radii", radii, None, n)
    rho = _inputs.batch("turn_radii", turn_radii, None, n)
    direction = _inputs.direction(direction)
    if np.any(r <= 0.0):
        raise ValueError("radii must be > 0")
    if np.any(rho <= 0.0):
        raise ValueError("turn_radii must be > 0")
    cols = tuple(np.ascontiguousarray(a) for a in (st[:, 0], st[:, 1], st[:, 2], ce[:, 0], ce[:, 1], r, rho))
    sigma = np.empty(n)
    if _scalar.JIT:  # the compiled kernel (which also drops zero-length pieces); declined rows
        # through numpy, in the batch's own chunks
        slot = np.empty(n, dtype=np.int64)
        seg = np.empty((n, 3))
        codes = np.empty((n, 3), dtype=np.int64)
        _scalar.solve_rows(*cols, *_scalar.TABLES[direction], _scalar.SLOT_CODES[direction], slot, seg, codes,
                           sigma)
        declined = np.flatnonzero(slot < 0)
        if declined.size:
            raw_codes = np.zeros((n, 3), dtype=np.int64)
            raw_seg = np.zeros((n, 3))
            _solve_numpy(cols, direction, sigma, raw_codes, raw_seg, declined)
            codes[declined], seg[declined] = _compact(raw_codes[declined], raw_seg[declined])
    else:
        codes = np.zeros((n, 3), dtype=np.int64)
        seg = np.zeros((n, 3))
        _solve_numpy(cols, direction, sigma, codes, seg)
        codes, seg = _compact(codes, seg)
    word = _WORDS.take(codes[:, 0] * 16 + codes[:, 1] * 4 + codes[:, 2])
    length = seg[:, 0] + seg[:, 1] + seg[:, 2]
    direction_arr = _DIRECTION_NAMES.take((sigma > 0).view(np.int8))
    out = dict(length=length, word=word, segment_lengths=seg, direction=direction_arr,
               starts=np.array(st, dtype=float), turn_radii=np.array(rho, dtype=float))
    for arr in out.values():
        arr.flags.writeable = False
    return BatchPaths(**out)
