"""Legs between loiters: from a departure pose tangent to one loiter circle to the next circle.

Local frame x east, y north (m); angles at a circle's centre (rad, from +x, CCW); ``sigma`` +1
for a ccw circulation, -1 for cw. The derivation of what is closed-form is in docs/tour.md:

* leaving as soon as the turns are flown is optimal whenever the loiter circle is no tighter than
  the turn radius (flying on along the circle is itself a path, so the exact solver's length from
  any later point plus that arc is never shorter): :func:`legs_after_arrival`;
* the best departure anywhere on the circle (the leg's lower bound whatever the arrival, the cost
  matrix's entry) is a 1-D optimum of the solver's length over the departure angle:
  :func:`free_departure_legs`, solved by :func:`loiterpath.tour.minimize.minimize`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dubins import shortest_paths_to_circle
from .circle_poses import TWO_PI, angle_of, tangent_poses

_KIND_SIGN = {"L": 1.0, "R": -1.0, "S": 0.0, " ": 0.0}


def _word_codes(word: np.ndarray) -> np.ndarray:
    """Small integer per distinct word (for detecting path type changes)."""
    _, inv = np.unique(word, return_inverse=True)
    return inv.reshape(word.shape)


def path_ends(word: np.ndarray, seg: np.ndarray, starts: np.ndarray, rho) -> np.ndarray:
    """End poses (n, 3) of batch paths (``word`` (n,), ``seg`` (n, 3) m) flown from ``starts``."""
    n = starts.shape[0]
    x, y, th = (starts[:, 0].copy(), starts[:, 1].copy(), starts[:, 2].copy())
    rho = np.broadcast_to(np.asarray(rho, dtype=float), (n,))
    uniq, inv = np.unique(word, return_inverse=True)
    signs = np.array([[_KIND_SIGN[c] for c in (str(w) + "   ")[:3]] for w in uniq]).reshape(-1, 3)
    k_all = signs[inv.reshape(-1)]
    for q in range(3):
        k = k_all[:, q]
        ln = seg[:, q]
        turn = k != 0.0
        th2 = th + k * ln / rho
        kk = np.where(turn, k, 1.0)
        x = np.where(turn, x + kk * rho * (np.sin(th2) - np.sin(th)), x + ln * np.cos(th))
        y = np.where(turn, y - kk * rho * (np.cos(th2) - np.cos(th)), y + ln * np.sin(th))
        th = th2
    return np.column_stack([x, y, np.mod(th, TWO_PI)])


@dataclass(frozen=True)
class Legs:
    """A batch of legs: ``length`` (n,) m of the solver's path, ``departure`` (n,) rad on the
    from-circle, ``arrival`` (n,) rad on the to-circle, ``word`` (n,) str."""

    length: np.ndarray
    departure: np.ndarray
    arrival: np.ndarray
    word: np.ndarray


def solve_from_poses(starts: np.ndarray, cx, cy, r, rho, sigma_to, *, ends: bool = True):
    """The exact solver from ``starts`` (n, 3) to circles (``cx``, ``cy``, ``r``) circulating
    ``sigma_to`` (n,) (+1 ccw, -1 cw): (length (n,), word (n,), arrival angle (n,) or None)."""
    n = starts.shape[0]
    cx, cy, r, rho, sigma_to = (np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in (cx, cy, r, rho, sigma_to))
    length = np.empty(n)
    word = np.empty(n, dtype="<U3")
    seg = np.empty((n, 3))
    for sg, name in ((1.0, "ccw"), (-1.0, "cw")):
        sel = np.flatnonzero(sigma_to == sg)
        if not sel.size:
            continue
        b = shortest_paths_to_circle(starts[sel], np.column_stack([cx[sel], cy[sel]]), r[sel], rho[sel], name)
        length[sel] = b.length
        word[sel] = b.word
        seg[sel] = b.segment_lengths
    arrival = None
    if ends:
        end = path_ends(word, seg, starts, rho)
        arrival = angle_of(cx, cy, end[:, 0], end[:, 1])
    return length, word, arrival


def free_departure_legs(fx, fy, fr, fsigma, tx, ty, tr, tsigma, rho, *, grid: int = 16,
                        breakpoints: bool = True) -> Legs:
    """Per leg, the best departure anywhere on the from-circle (``fx``, ``fy``, ``fr`` m, circulating
    ``fsigma``) to the to-circle (``tx``, ``ty``, ``tr``, arriving ``tsigma``) at turn radius ``rho``:
    min over phi of the solver's length from the tangent pose at phi (arrays (n,) or scalars)."""
    from .minimize import minimize

    arrs = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (fx, fy, fr, fsigma, tx, ty, tr, tsigma, rho)))
    fx, fy, fr, fsigma, tx, ty, tr, tsigma, rho = (np.atleast_1d(a) for a in arrs)
    n = fx.shape[0]

    def f(rows, phi):
        starts = tangent_poses(fx[rows], fy[rows], fr[rows], phi, fsigma[rows])
        length, word, _ = solve_from_poses(starts, tx[rows], ty[rows], tr[rows], rho[rows], tsigma[rows], ends=False)
        return length, _word_codes(word)

    # the bound holds where flying the loiter circle is a path at this turn radius
    rate = np.where(fr >= rho, fr, np.nan)
    ok_rate = bool(np.all(np.isfinite(rate)))
    m = minimize(f, np.zeros(n), np.full(n, TWO_PI), periodic=True, grid=grid, breakpoints=breakpoints,
                 forward_rate=rate if ok_rate else None, forward_sign=fsigma if ok_rate else None)
    phi = np.mod(m.x, TWO_PI)
    starts = tangent_poses(fx, fy, fr, phi, fsigma)
    length, word, arrival = solve_from_poses(starts, tx, ty, tr, rho, tsigma)
    return Legs(length=length, departure=phi, arrival=arrival, word=word)


def legs_after_arrival(arrival, fx, fy, fr, fsigma, tx, ty, tr, tsigma, rho, *, grid: int = 16) -> Legs:
    """Per leg, the best departure given the ``arrival`` angle (rad) on the from-circle: the minimum
    over the arc s flown on beyond it (s in [0, 2 pi) rad) of fr * s + the solver's length from
    there. Closed form where fr >= rho: s = 0 (docs/tour.md); otherwise a 1-D minimisation."""
    from .minimize import minimize

    arrs = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (arrival, fx, fy, fr, fsigma, tx, ty, tr, tsigma, rho)))
    arrival, fx, fy, fr, fsigma, tx, ty, tr, tsigma, rho = (np.atleast_1d(a) for a in arrs)
    n = fx.shape[0]
    s = np.zeros(n)
    tight = np.flatnonzero(fr < rho)
    if tight.size:
        def f(rows, sv):
            g = tight[rows]
            starts = tangent_poses(fx[g], fy[g], fr[g], arrival[g] + fsigma[g] * sv, fsigma[g])
            length, word, _ = solve_from_poses(starts, tx[g], ty[g], tr[g], rho[g], tsigma[g], ends=False)
            return fr[g] * sv + length, _word_codes(word)

        m = minimize(f, np.zeros(tight.size), np.full(tight.size, TWO_PI), periodic=False, grid=grid)
        s[tight] = m.x
    phi = np.mod(arrival + fsigma * s, TWO_PI)
    starts = tangent_poses(fx, fy, fr, phi, fsigma)
    length, word, arr = solve_from_poses(starts, tx, ty, tr, rho, tsigma)
    return Legs(length=length, departure=phi, arrival=arr, word=word)


__all__ = ["Legs", "free_departure_legs", "legs_after_arrival", "solve_from_poses", "path_ends"]
