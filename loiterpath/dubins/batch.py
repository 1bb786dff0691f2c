"""Vectorised exact solver: shortest Dubins paths from many poses to many circles at once.

Same closed-form candidates as :func:`loiterpath.dubins.shortest_path_to_circle` (the formulas live
once in :mod:`._families`), evaluated with numpy over all problems; results agree with the scalar
solver bit for bit. Frame: local, x east, y north, metres; headings radians from +x, CCW.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _families as fam
from . import _inputs
from .path import DubinsPath, Segment

_SIGMAS = {"ccw": (1.0,), "cw": (-1.0,), "either": (1.0, -1.0)}
_PLANS = {key: fam.plan(s) for key, s in _SIGMAS.items()}
_CHUNK = 4096
#: Word of each code triple c0*16 + c1*4 + c2 (codes 0 none, 1 L, 2 R, 3 S), after compaction.
_WORDS = np.array(
    ["".join(fam.CODE_KIND[(i >> sh) & 3] for sh in (4, 2, 0)) for i in range(64)], dtype="<U3"
)
_SIGN = np.array(fam.CODE_SIGN)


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


def _solve_chunk(x0, y0, th0, cx, cy, r, rho, direction):
    """(sigma, codes (n, 3), segment lengths (n, 3)) for one chunk of problems."""
    ops = fam.VECTOR
    n = x0.shape[0]
    px = x0 - cx
    py = y0 - cy
    hx = np.cos(th0)
    hy = np.sin(th0)
    scale, tol, vtol, htol, hslope = fam.tolerances(ops, x0, y0, cx, cy, px, py, r, rho)
    ctx = fam.context(ops, px, py, hx, hy, r, rho, tol)
    Ls, segs, codes, sigmas = [], [], [], []
    best = None
    for name, params, outputs in _PLANS[direction]:
        need = fam.family_needed(name, params, ctx[("c1", params[0])][2], r, rho, tol) \
            if name in ("arc", "cc", "ccc") else None
        if name == "ccc":
            if best is None:
                best = np.min(np.array(Ls), axis=0)
            need = need & (best > fam.ccc_floor(rho))
        if need is None:
            found = fam.evaluate(ops, name, params, ctx)
        else:
            idx = np.flatnonzero(need)
            if idx.size:
                sub = {key: (tuple(v[idx] for v in val) if isinstance(key, tuple) else val[idx])
                       for key, val in ctx.items() if not isinstance(key, tuple) or key[0] == "c1"}
                found = fam._put(idx, n, fam.evaluate(ops, name, params, sub))
            else:
                continue  # no row has this family: leave its slots out (order is kept)
        for i, code, sigma in outputs:
            L, a1, a2, a3 = found[i]
            Ls.append(L)
            segs.append((a1, a2, a3))
            codes.append(code)
            sigmas.append(sigma)
    L = np.array(Ls)  # (M, n)
    seg = np.empty((len(segs), 3, n))
    for j, (a1, a2, a3) in enumerate(segs):
        seg[j, 0] = a1
        seg[j, 1] = a2
        seg[j, 2] = a3
    code_arr = np.array(codes, dtype=np.int64)  # (M, 3)
    sig_arr = np.array(sigmas)
    cols = np.arange(n)
    chosen = np.zeros(n, dtype=np.int64)
    todo = cols
    L0 = L.copy()
    for relax in fam.VERIFY_RELAX:  # a relaxed second pass only where nothing verified (never seen)
        if relax != fam.VERIFY_RELAX[0]:
            L[:, todo] = L0[:, todo]
        exhausted = []
        while todo.size:
            Lt = L[:, todo]
            lmin = Lt.min(axis=0)
            done = ~np.isfinite(lmin)
            if done.any():
                exhausted.append(todo[done])
                todo = todo[~done]
                Lt = Lt[:, ~done]
                lmin = lmin[~done]
                if not todo.size:
                    break
            thr = lmin + fam.TIE_REL * (lmin + scale[todo])
            j = np.argmax(Lt <= thr, axis=0)
            sg = seg[j, :, todo]
            kinds = _SIGN[code_arr[j]]
            x, y, th = fam.integrate(ops, px[todo], py[todo], th0[todo], rho[todo], kinds.T, sg.T)
            htol_j = htol[todo] + hslope[todo] * Lt[j, np.arange(todo.size)]
            good = fam.verify(ops, x, y, th, r[todo], sig_arr[j], relax * vtol[todo], relax * htol_j)
            chosen[todo[good]] = j[good]
            L[j[~good], todo[~good]] = np.inf
            todo = todo[~good]
        todo = np.concatenate(exhausted) if exhausted else todo
    if todo.size:
        raise RuntimeError("no candidate path verified (internal error); please report the inputs")
    return sig_arr[chosen], code_arr[chosen], seg[chosen, :, cols]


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
    sigma = np.empty(n)
    codes = np.zeros((n, 3), dtype=np.int64)
    seg = np.zeros((n, 3))
    for lo in range(0, n, _CHUNK):
        hi = min(n, lo + _CHUNK)
        sl = slice(lo, hi)
        sigma[sl], codes[sl], seg[sl] = _solve_chunk(
            np.ascontiguousarray(st[sl, 0]), np.ascontiguousarray(st[sl, 1]),
            np.ascontiguousarray(st[sl, 2]), np.ascontiguousarray(ce[sl, 0]),
            np.ascontiguousarray(ce[sl, 1]), np.ascontiguousarray(r[sl]),
            np.ascontiguousarray(rho[sl]), direction)
    # Drop zero-length pieces, keeping flight order.
    keep = (codes > 0) & (seg > 0.0)
    order = np.argsort(~keep, axis=1, kind="stable")
    seg = np.where(keep, seg, 0.0)
    codes = np.where(keep, codes, 0)
    seg = np.take_along_axis(seg, order, axis=1)
    codes = np.take_along_axis(codes, order, axis=1)
    word = _WORDS[codes[:, 0] * 16 + codes[:, 1] * 4 + codes[:, 2]]
    length = seg[:, 0] + seg[:, 1] + seg[:, 2]
    direction_arr = np.where(sigma > 0, "ccw", "cw")
    out = dict(length=length, word=word, segment_lengths=seg, direction=direction_arr,
               starts=np.array(st, dtype=float), turn_radii=np.array(rho, dtype=float))
    for arr in out.values():
        arr.flags.writeable = False
    return BatchPaths(**out)
