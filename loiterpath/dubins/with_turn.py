"""Shortest path to a circle for an aircraft already in a turn: the first turn goes its way.

A Dubins path assumes the curvature changes at once. An aircraft banked one way needs about a
second to bank the other way, and a path that starts with the opposite turn is flown far off
(docs/sim-fidelity.md, "start reversals"). The paths here start with the current turn or straight:
words ``T S R`` and ``T S L`` with ``T`` the current turn, any segment possibly of zero length
(so R, RS, SR, SL for a right turn), except that a reversal (``T S T'``, or ``S T'`` from the
start) keeps a straight of at least :data:`REVERSAL_STRAIGHT_RHO` turn radii: without it the word
shrinks to a reversal right after the start, the very thing avoided (a fixed-wing reverses a
30-50 deg bank in about a second, some 0.4-0.5 rho).

Chen's closed form does not apply (its CSC candidates are the stationary ones; here the optimum can
sit on the boundary of a zero first arc), so the arrival angle is searched: a dense grid with
:func:`loiterpath.dubins.c2c` word lengths, then a golden section around every local minimum.
Frame: local, x east, y north, metres; headings radians from +x, counter-clockwise.
"""

from __future__ import annotations

import math

import numpy as np

from . import _inputs
from .c2c import _SNAP, _centre_differences, _words_scalar, _words_vector, centre_differences_v
from .circle import shortest_path_to_circle
from .path import DubinsPath, Segment

#: arrival angles of the grid, per circulation
GRID = 720
#: the shortest straight (in turn radii) between the first turn and a last turn the other way
REVERSAL_STRAIGHT_RHO = 0.5
_PHI = (math.sqrt(5.0) - 1.0) / 2.0
#: word rows of c2c's six (LSL RSR LSR RSL RLR LRL) allowed per current turn
_ROWS = {"cw": (1, 3), "ccw": (0, 2)}
_WORD = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")


def _goal(phi, cx: float, cy: float, r: float, sg: float):
    return cx + r * np.cos(phi), cy + r * np.sin(phi), phi + sg * 0.5 * math.pi


def _grid_lengths(x0, y0, th0, cx, cy, r, rho, sg, rows, snap):
    """(GRID,) arrival angles and the shortest allowed length (units of rho) at each."""
    phi = np.linspace(0.0, 2.0 * math.pi, GRID, endpoint=False)
    gx, gy, gth = _goal(phi, cx, cy, r, sg)
    vll, vrr, vlr, vrl = centre_differences_v(x0, y0, th0, gx, gy, gth, rho)
    totals, segs = _words_vector(vll, vrr, vlr, vrl, np.full_like(phi, th0), gth, segments=True, snap=snap)
    mixed = np.where(segs[rows[1], 1] >= REVERSAL_STRAIGHT_RHO, totals[rows[1]], np.inf)
    return phi, np.minimum(totals[rows[0]], mixed)


def _best_at(phi: float, x0, y0, th0, cx, cy, r, rho, sg, rows, snap):
    """(total in rho, word row, (t, p, q) in rho) of the shortest allowed word arriving at ``phi``."""
    gx, gy, gth = (float(v) for v in _goal(phi, cx, cy, r, sg))
    words = _words_scalar(*_centre_differences((x0, y0, th0), (gx, gy, gth), rho), snap=snap)
    best = (math.inf, rows[0], (0.0, 0.0, 0.0))
    for k in rows:
        if k == rows[1] and words[k] is not None and words[k][1] < REVERSAL_STRAIGHT_RHO:
            continue
        if words[k] is not None and sum(words[k]) < best[0]:
            best = (sum(words[k]), k, words[k])
    return best


def _golden(f, a: float, b: float, tol: float = 1e-12):
    """The best (value, ...) tuple ``f`` gave at the midpoint (the grid point: an isolated optimum,
    e.g. a start already on a tangent, is found only there) or while golden-section searching [a, b]."""
    c, d = b - _PHI * (b - a), a + _PHI * (b - a)
    fc, fd = f(c), f(d)
    best = min(fc, fd, f(0.5 * (a + b)), key=lambda v: v[0])
    while b - a > tol:
        if fc[0] <= fd[0]:
            b, d, fd = d, c, fc
            c = b - _PHI * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _PHI * (b - a)
            fd = f(d)
        best = min(best, fc, fd, key=lambda v: v[0])
    return best


def keeps_turn(path: DubinsPath, turn: str) -> bool:
    """Whether ``path`` is one of this module's words for an aircraft turning ``turn`` ("cw"/"ccw")."""
    side = "R" if turn == "cw" else "L"
    w = path.word
    if w[:1] not in (side, "S", "") or "LR" in w or "RL" in w:
        return False
    if len(w) == 3 and w[0] != w[2]:
        return path.segments[1].length >= REVERSAL_STRAIGHT_RHO * path.turn_radius
    if w == "S" + ("L" if side == "R" else "R"):  # rolled out, then the other way
        return path.segments[0].length >= REVERSAL_STRAIGHT_RHO * path.turn_radius
    return True


def shortest_path_with_turn(start, center, radius, turn_radius, direction: str, turn: str) -> DubinsPath:
    """Shortest path from ``start`` (x, y, theta) to the circle (``center``, ``radius`` m) flown at
    ``turn_radius`` m, arriving ``direction`` ("cw", "ccw", "either"), for an aircraft turning
    ``turn`` ("cw" = right, "ccw" = left, as seen from above): its first turn goes that way, or it
    starts straight (module doc). Raises ValueError naming a bad argument."""
    x0, y0, th0 = _inputs.pose("start", start)
    cx, cy = _inputs.point("center", center)
    r = _inputs.positive("radius", radius)
    rho = _inputs.positive("turn_radius", turn_radius)
    direction = _inputs.direction(direction)
    if turn not in _ROWS:
        raise ValueError(f"turn must be 'cw' or 'ccw', got {turn!r}")
    free = shortest_path_to_circle((x0, y0, th0), (cx, cy), r, rho, direction)
    if keeps_turn(free, turn):  # the exact optimum of all paths is one of these: done
        return free
    rows = _ROWS[turn]
    mag = max(abs(x0), abs(y0), abs(cx) + r, abs(cy) + r) / rho
    snap = max(_SNAP, 16.0 * np.finfo(float).eps * mag)
    best = (math.inf, rows[0], (0.0, 0.0, 0.0), 1.0)
    step = 2.0 * math.pi / GRID
    for sg in ((1.0, -1.0) if direction == "either" else ((1.0,) if direction == "ccw" else (-1.0,))):
        phi, vals = _grid_lengths(x0, y0, th0, cx, cy, r, rho, sg, rows, snap)
        prev, nxt = np.roll(vals, 1), np.roll(vals, -1)
        for i in np.flatnonzero((vals <= prev) & (vals <= nxt) & np.isfinite(vals)):
            found = _golden(lambda p: _best_at(p, x0, y0, th0, cx, cy, r, rho, sg, rows, snap),
                            float(phi[i]) - step, float(phi[i]) + step)
            if found[0] < best[0]:
                best = found + (sg,)
    total, k, (t, p, q), sg = best
    segs = tuple(Segment(kind, ln * rho) for kind, ln in zip(_WORD[k], (t, p, q)) if ln * rho > 1e-9)
    return DubinsPath(start=(x0, y0, th0), segments=segs, turn_radius=rho, direction="ccw" if sg > 0 else "cw")
