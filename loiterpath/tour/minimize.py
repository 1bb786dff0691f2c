"""Vectorised 1-D minimisation of piecewise-smooth functions of an angle (many problems at once).

Used on the exact solver's length as a function of a departure angle (docs/tour.md): a coarse
grid brackets every local minimum, each bracket of the best ones is refined by golden-section
search (smallest value seen kept), and the points where the solver's path type changes (where the
length has a kink, and a minimum can sit) are located by bisection on the word and evaluated. An
optional one-sided Lipschitz bound (``forward_rate``) skips the intervals that cannot hold anything
shorter than the best found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0
#: Golden-section iterations: a 0.8 rad bracket shrinks to 4e-10 rad, where a smooth minimum's
#: value is exact to rounding (the error is quadratic in the angle).
GOLDEN_ITERS = 45
#: Bisection iterations for a word change: a 0.4 rad interval to 4e-13 rad.
BISECT_ITERS = 40

#: f(rows, x) -> (values, word codes): the function of problems ``rows`` at points ``x`` (same shape).
Objective = Callable[[np.ndarray, np.ndarray], "tuple[np.ndarray, np.ndarray]"]


@dataclass(frozen=True)
class Minimum:
    """Per problem: the smallest ``value`` found and its argument ``x`` (arrays (n,))."""

    value: np.ndarray
    x: np.ndarray


def _golden(f: Objective, rows, a, b, best_v, best_x):
    c = b - _INVPHI * (b - a)
    d = a + _INVPHI * (b - a)
    fc, _ = f(rows, c)
    fd, _ = f(rows, d)
    for _ in range(GOLDEN_ITERS):
        for fv, xv in ((fc, c), (fd, d)):
            better = fv < best_v
            best_v = np.where(better, fv, best_v)
            best_x = np.where(better, xv, best_x)
        left = fc <= fd  # the minimum is in [a, d]
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        new_c = b - _INVPHI * (b - a)
        new_d = a + _INVPHI * (b - a)
        x_new = np.where(left, new_c, new_d)
        f_new, _ = f(rows, x_new)
        fc, fd, c, d = (np.where(left, f_new, fd), np.where(left, fc, f_new),
                        np.where(left, x_new, d), np.where(left, c, x_new))
    for fv, xv in ((fc, c), (fd, d)):
        better = fv < best_v
        best_v = np.where(better, fv, best_v)
        best_x = np.where(better, xv, best_x)
    return best_v, best_x


def _bisect_words(f: Objective, rows, a, b, word_a):
    """Both sides (x, value) of a word change inside [a, b] (word_a at a, another at b)."""
    for _ in range(BISECT_ITERS):
        m = 0.5 * (a + b)
        _, wm = f(rows, m)
        same = wm == word_a
        a = np.where(same, m, a)
        b = np.where(same, b, m)
    va, _ = f(rows, a)
    vb, _ = f(rows, b)
    return a, va, b, vb


def minimize(f: Objective, lo, width, *, periodic: bool, grid: int = 16, minima: int = 3,
             breakpoints: bool = True, forward_rate: Optional[np.ndarray] = None,
             forward_sign: Optional[np.ndarray] = None) -> Minimum:
    """Minimise ``f`` over [``lo``, ``lo`` + ``width``] per problem (``lo``, ``width`` (n,) rad);
    ``periodic``: the interval is a whole turn. ``grid`` points bracket the minima, the ``minima``
    best brackets are golden-section refined, word changes bisected (``breakpoints``).

    ``forward_rate`` (n,) (m/rad) with ``forward_sign`` (n,) (+1: x increasing): the function
    cannot fall faster than that rate moving in that sense (the solver's length along a loiter
    circle no tighter than the turn radius: flying the circle is a path), which rules out intervals
    whose bound exceeds the best value found; None: no bound.
    """
    lo = np.asarray(lo, dtype=float)
    width = np.broadcast_to(np.asarray(width, dtype=float), lo.shape)
    n = lo.shape[0]
    k = grid if periodic else grid + 1
    step = width / grid
    X = lo[:, None] + step[:, None] * np.arange(k)[None, :]
    rows_g = np.repeat(np.arange(n), k)
    V, W = f(rows_g, X.ravel())
    V = V.reshape(n, k)
    W = W.reshape(n, k)
    j0 = np.argmin(V, axis=1)
    best_v = V[np.arange(n), j0]
    best_x = X[np.arange(n), j0]
    inf_col = np.full((n, 1), np.inf)
    if periodic:
        left, right = np.roll(V, 1, axis=1), np.roll(V, -1, axis=1)
    else:
        left = np.hstack([inf_col, V[:, :-1]])
        right = np.hstack([V[:, 1:], inf_col])
    masked = np.where((V <= left) & (V <= right), V, np.inf)
    order = np.argsort(masked, axis=1, kind="stable")[:, :minima]
    rr = np.repeat(np.arange(n), order.shape[1])
    cc = order.ravel()
    keep = np.isfinite(masked[rr, cc])
    rr, cc = rr[keep], cc[keep]
    if rr.size:
        a = X[rr, cc] - step[rr]
        b = X[rr, cc] + step[rr]
        if not periodic:
            a = np.maximum(a, lo[rr])
            b = np.minimum(b, lo[rr] + width[rr])
        v, x = _golden(f, rr, a, b, V[rr, cc], X[rr, cc])
        np.minimum.at(best_v, rr, v)  # then the argument of the smallest per row
        hit = v <= best_v[rr]
        best_x[rr[hit]] = x[hit]
    if breakpoints:
        if periodic:
            Wn = np.roll(W, -1, axis=1)
            Vn = np.roll(V, -1, axis=1)
            Xn = X + step[:, None]
        else:
            Wn, Vn, Xn = W[:, 1:], V[:, 1:], X[:, 1:]
            W, V, X = W[:, :-1], V[:, :-1], X[:, :-1]
        change = W != Wn
        if forward_rate is not None:
            start_v = np.where((forward_sign > 0)[:, None], V, Vn)
            bound = start_v - (forward_rate * step)[:, None]
            change &= bound < best_v[:, None]
        br, bc = np.nonzero(change)
        if br.size:
            xa, va, xb, vb = _bisect_words(f, br, X[br, bc], Xn[br, bc], W[br, bc])
            for xv, vv in ((xa, va), (xb, vb)):
                np.minimum.at(best_v, br, vv)
                hit = vv <= best_v[br]
                best_x[br[hit]] = xv[hit]
    return Minimum(value=best_v, x=best_x)
