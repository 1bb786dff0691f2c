"""Configuration-to-configuration Dubins paths: the classic six words LSL RSR LSR RSL RLR LRL.

Frame: local, x east, y north, metres; heading theta in radians from +x, counter-clockwise.

Every word is computed from its two turn circles: with ``C_s`` the centre of the start's left or
right turn circle and ``C_g`` that of the goal, everything depends only on the centre difference
``v = (C_g - C_s) / rho`` (normalised by the turn radius ``rho``), the start heading and the goal
heading. Working in the world frame (no rotation into a start-goal frame) lets the discretisation
baseline (:mod:`loiterpath.dubins.dbm`) feed the same kernel with centre differences it builds
cheaply from a table of arrival angles.

Numerical traps handled here:

* a turn angle that should be 0 but comes out as ``2*pi - 1e-15`` (a spurious full loop): angles
  are reduced modulo ``2*pi`` with a small shift so that values within a tolerance below ``2*pi``
  become (almost) 0. The tolerance is 1e-12 rad, or the rounding level of the coordinates
  (16 eps * |coordinate| / rho) when that is larger: at mission scale (1e5 m) a goal cannot be
  placed on a turn circle more exactly than that. For the angles of a straight (CSC words) that
  rounding of the centre difference is seen from its length: the angle's error is the rounding
  divided by the normalised centre distance (or straight length), so the tolerance is divided by
  it too (when it exceeds 1). Far goals (1e7 turn radii) need real first arcs of ~1e-8 rad,
  which a tolerance of the coordinates' rounding would drop (an error multiplied by the lever
  arm of the straight);
* square-root / arcsine arguments just outside their domain (tangent turn circles): clipped
  within a tolerance, declared infeasible beyond it;
* coincident turn circles (``|v| = 0``, e.g. the goal on the start's turn circle): the direction
  of the straight is undefined, the word degenerates to a single arc;
* ties between words: the first word in :data:`WORDS` order within a relative ``1e-12`` of the
  minimum wins, so the choice is deterministic.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from . import _inputs
from .path import DubinsPath, Segment

__all__ = ["WORDS", "shortest_path", "c2c_lengths"]

#: The six candidate words, in the order used for word indices and for breaking ties.
WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")

TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / TWO_PI
# A turn angle within _SNAP (rad) below 2*pi is a rounding artefact of 0 (a full loop is never
# shorter than no loop, and flying it returns to the same pose). Keep these tolerances tight: near
# tangent turn circles the Dubins distance is not Lipschitz in the goal, so a loose tolerance
# accepts "paths" that miss the goal by 1e-10 but are 1e-8 shorter than any real one.
_SNAP = 1e-12
# Normalised centre distance below which two turn circles are taken as coincident.
_ZERO = 1e-12
# Relative slack on the feasibility of LSR/RSL (|v| >= 2) and RLR/LRL (|v| <= 4).
_DOMAIN = 1e-14
# Relative slack when choosing among (nearly) equally short words.
_TIE = 1e-12
# Normalised segment lengths below this are rounding noise and are dropped from built paths.
_TINY = 1e-11
_EPS = float(np.finfo(float).eps)


# --------------------------------------------------------------------------------------------
# scalar kernel (math module: ~10x faster than numpy on single problems)
# --------------------------------------------------------------------------------------------


def _mod_s(x: float, snap: float = _SNAP) -> float:
    """x modulo 2*pi in [-snap, 2*pi - snap): values just below 2*pi map to ~0."""
    return x - TWO_PI * math.floor((x + snap) * _INV_TWO_PI)


def _angle_snap_s(snap: float, dist: float) -> float:
    """Angle snap for a straight's direction: ``snap`` (coordinate rounding, normalised) seen from
    a normalised distance ``dist`` (the rounding rotates the straight by ~snap / dist)."""
    if dist <= 1.0:
        return snap
    a = snap / dist
    return a if a > _SNAP else _SNAP


def _tolerances(magnitude: float) -> tuple[float, float]:
    """(snap/zero tolerance, domain tolerance) for coordinates of ``magnitude`` turn radii.

    Differences of coordinates this large carry rounding of ~eps * magnitude, which no exact
    test can see through; tolerances never go below that level.
    """
    s = 16.0 * _EPS * magnitude
    return max(_SNAP, s), max(_DOMAIN, s)


def _words_scalar(vll, vrr, vlr, vrl, th0: float, th1: float, snap: float = _SNAP, dom: float = _DOMAIN) -> list:
    """(t, p, q) in units of rho for the six words (None where infeasible).

    ``vll`` = C_g(L) - C_s(L), ``vrr`` = C_g(R) - C_s(R), ``vlr`` = C_g(R) - C_s(L),
    ``vrl`` = C_g(L) - C_s(R), each an (x, y) pair in units of rho. ``snap``: angles within it
    below 2*pi count as 0 and circles closer than it coincide; ``dom``: slack on |v| >= 2, <= 4.
    """
    out: list = [None] * 6
    # LSL
    vx, vy = vll
    d = math.hypot(vx, vy)
    if d < snap:
        out[0] = (_mod_s(th1 - th0, snap), 0.0, 0.0)
    else:
        psi = math.atan2(vy, vx)
        a = _angle_snap_s(snap, d)
        out[0] = (_mod_s(psi - th0, a), d, _mod_s(th1 - psi, a))
    # RSR
    vx, vy = vrr
    d = math.hypot(vx, vy)
    if d < snap:
        out[1] = (_mod_s(th0 - th1, snap), 0.0, 0.0)
    else:
        psi = math.atan2(vy, vx)
        a = _angle_snap_s(snap, d)
        out[1] = (_mod_s(th0 - psi, a), d, _mod_s(psi - th1, a))
    # LSR
    vx, vy = vlr
    d2 = vx * vx + vy * vy
    if d2 >= 4.0 * (1.0 - dom):
        p = math.sqrt(max(d2 - 4.0, 0.0))
        psi = math.atan2(vy * p + 2.0 * vx, vx * p - 2.0 * vy)
        a = _angle_snap_s(snap, p)
        out[2] = (_mod_s(psi - th0, a), p, _mod_s(psi - th1, a))
    # RSL
    vx, vy = vrl
    d2 = vx * vx + vy * vy
    if d2 >= 4.0 * (1.0 - dom):
        p = math.sqrt(max(d2 - 4.0, 0.0))
        psi = math.atan2(vy * p - 2.0 * vx, vx * p + 2.0 * vy)
        a = _angle_snap_s(snap, p)
        out[3] = (_mod_s(th0 - psi, a), p, _mod_s(th1 - psi, a))
    # RLR
    vx, vy = vrr
    d = math.hypot(vx, vy)
    if d <= 4.0 * (1.0 + dom):
        p = TWO_PI - 2.0 * math.asin(min(0.25 * d, 1.0))
        t = _mod_s(th0 - math.atan2(vy, vx) + 0.5 * p, snap)
        out[4] = (t, _mod_s(p, snap), _mod_s(th0 - th1 - t + p, snap))
    # LRL
    vx, vy = vll
    d = math.hypot(vx, vy)
    if d <= 4.0 * (1.0 + dom):
        p = TWO_PI - 2.0 * math.asin(min(0.25 * d, 1.0))
        t = _mod_s(math.atan2(vy, vx) - th0 + 0.5 * p, snap)
        out[5] = (t, _mod_s(p, snap), _mod_s(th1 - th0 - t + p, snap))
    return out


def _pick(totals: Sequence[float]) -> int:
    """Index of the first word within the tie tolerance of the minimum (inf = infeasible)."""
    best = min(totals)
    lim = best + _TIE * (best + 1.0)
    for k, v in enumerate(totals):
        if v <= lim:
            return k
    return 0  # pragma: no cover - LSL and RSR are always feasible


def _centre_differences(start, goal, rho: float):
    """The four normalised centre differences (LL, RR, LR, RL) and the two headings."""
    x0, y0, th0 = start
    x1, y1, th1 = goal
    ex = (x1 - x0) / rho
    ey = (y1 - y0) / rho
    c0, s0 = math.cos(th0), math.sin(th0)
    c1, s1 = math.cos(th1), math.sin(th1)
    # left centre = p + rho*(-sin, cos); right centre = p + rho*(sin, -cos)
    vll = (ex - s1 + s0, ey + c1 - c0)
    vrr = (ex + s1 - s0, ey - c1 + c0)
    vlr = (ex + s1 + s0, ey - c1 - c0)
    vrl = (ex - s1 - s0, ey + c1 + c0)
    return vll, vrr, vlr, vrl, th0, th1


def centre_differences_v(x0, y0, th0, x1, y1, th1, rho):
    """:func:`_centre_differences` on arrays (numpy broadcasting): (LL, RR, LR, RL) pairs."""
    ex = (x1 - x0) / rho
    ey = (y1 - y0) / rho
    c0, s0 = np.cos(th0), np.sin(th0)
    c1, s1 = np.cos(th1), np.sin(th1)
    return ((ex - s1 + s0, ey + c1 - c0), (ex + s1 - s0, ey - c1 + c0),
            (ex + s1 + s0, ey - c1 - c0), (ex - s1 - s0, ey + c1 + c0))


def shortest_path(start, goal, turn_radius) -> DubinsPath:
    """Shortest Dubins path from pose ``start`` to pose ``goal``.

    ``start`` and ``goal`` are (x, y, theta): metres, and radians from +x counter-clockwise;
    ``turn_radius`` is the minimum turn radius in metres. Returns a :class:`DubinsPath` (direction
    None) whose segments, flown from ``start``, end at ``goal``. Raises ValueError naming the
    argument on bad input.
    """
    start = _inputs.pose("start", start)
    goal = _inputs.pose("goal", goal)
    rho = _inputs.positive("turn_radius", turn_radius)
    mag = max(abs(start[0]), abs(start[1]), abs(goal[0]), abs(goal[1])) / rho
    words = _words_scalar(*_centre_differences(start, goal, rho), *_tolerances(mag))
    totals = [math.inf if w is None else w[0] + w[1] + w[2] for w in words]
    k = _pick(totals)
    word = WORDS[k]
    segs = tuple(
        Segment(kind, rho * v if v > _TINY else 0.0) for kind, v in zip(word, words[k])
    )
    return DubinsPath(start=start, segments=segs, turn_radius=rho, direction=None)


# --------------------------------------------------------------------------------------------
# vectorised kernel
# --------------------------------------------------------------------------------------------


def _mod_v(x: np.ndarray, snap=_SNAP) -> np.ndarray:
    """Element-wise x modulo 2*pi in [-snap, 2*pi - snap) (in place on ``x``)."""
    k = x + snap
    k *= _INV_TWO_PI
    np.floor(k, out=k)
    k *= TWO_PI
    x -= k
    return x


def _angle_snap_v(snap, dist):
    """Element-wise :func:`_angle_snap_s` (``snap`` >= _SNAP, scalar or array)."""
    return np.where(dist > 1.0, np.maximum(_SNAP, snap / np.maximum(dist, 1.0)), snap)


def _words_vector(vll, vrr, vlr, vrl, th0, th1, segments: bool, snap=_SNAP, dom=_DOMAIN):
    """Totals (6, ...) in units of rho, inf where infeasible; with ``segments`` also (6, 3, ...).

    The centre differences are (x, y) pairs of broadcastable arrays; th0/th1 broadcast with them.
    """
    shape = np.broadcast_shapes(vll[0].shape, np.shape(th0), np.shape(th1))
    totals = np.empty((6,) + shape)
    segs = np.empty((6, 3) + shape) if segments else None

    def store(k, t, p, q):
        if segs is not None:
            segs[k, 0] = t
            segs[k, 1] = p
            segs[k, 2] = q
        tot = totals[k]
        np.add(t, p, out=tot)
        tot += q
        return tot

    # ---- same-side words LSL (k=0, via vll) and RSR (k=1, via vrr)
    for k, (vx, vy), sgn in ((0, vll, 1.0), (1, vrr, -1.0)):
        d = np.hypot(vx, vy)
        psi = np.arctan2(vy, vx)
        a = _angle_snap_v(snap, d)
        if sgn > 0:
            t = _mod_v(psi - th0, a)
            q = _mod_v(th1 - psi, a)
        else:
            t = _mod_v(th0 - psi, a)
            q = _mod_v(psi - th1, a)
        zero = d < snap
        if zero.any():  # coincident circles: a single arc
            t = np.where(zero, _mod_v(np.broadcast_to(sgn * (th1 - th0), shape).copy(), snap), t)
            q = np.where(zero, 0.0, q)
            d = np.where(zero, 0.0, d)
        store(k, t, d, q)

    # ---- mixed words LSR (k=2, via vlr) and RSL (k=3, via vrl)
    for k, (vx, vy), sgn in ((2, vlr, 1.0), (3, vrl, -1.0)):
        d2 = vx * vx + vy * vy
        bad = d2 < 4.0 * (1.0 - dom)
        p = d2 - 4.0
        np.maximum(p, 0.0, out=p)
        np.sqrt(p, out=p)
        two = 2.0 * sgn
        psi = np.arctan2(vy * p + two * vx, vx * p - two * vy)
        a = _angle_snap_v(snap, p)
        if sgn > 0:
            t = _mod_v(psi - th0, a)
            q = _mod_v(psi - th1, a)
        else:
            t = _mod_v(th0 - psi, a)
            q = _mod_v(th1 - psi, a)
        tot = store(k, t, p, q)
        tot[bad] = np.inf

    # ---- CCC words RLR (k=4, via vrr) and LRL (k=5, via vll)
    for k, (vx, vy), sgn in ((4, vrr, -1.0), (5, vll, 1.0)):
        d = np.hypot(vx, vy)
        bad = d > 4.0 * (1.0 + dom)
        h = 0.25 * d
        np.minimum(h, 1.0, out=h)
        p = np.arcsin(h, out=h)
        p *= -2.0
        p += TWO_PI
        g = np.arctan2(vy, vx)
        if sgn < 0:  # RLR
            t = _mod_v(th0 - g + 0.5 * p, snap)
            q = _mod_v(th0 - th1 - t + p, snap)
        else:  # LRL
            t = _mod_v(g - th0 + 0.5 * p, snap)
            q = _mod_v(th1 - th0 - t + p, snap)
        p = _mod_v(p, snap)
        tot = store(k, t, p, q)
        tot[bad] = np.inf

    return totals, segs


def _min_words(vll, vrr, vlr, vrl, th0, th1, snap=_SNAP, dom=_DOMAIN) -> np.ndarray:
    """Shortest of the six words (units of rho) for each element: the same formulas as
    :func:`_words_vector`, reduced on the fly (no per-word storage; LSL/LRL share ``vll``'s norm
    and angle, RSR/RLR ``vrr``'s). Used by DBM, which needs only the minimum.
    """
    best = None

    # LSL and LRL share vll; RSR and RLR share vrr.
    for (vx, vy), same_l in ((vll, True), (vrr, False)):
        d = vx * vx
        d += vy * vy
        np.sqrt(d, out=d)  # not np.hypot: 10x slower, and these values cannot overflow
        g = np.arctan2(vy, vx)
        # CSC, same side: psi = g
        if same_l:
            t = _mod_v(g - th0, snap)
            q = _mod_v(th1 - g, snap)
        else:
            t = _mod_v(th0 - g, snap)
            q = _mod_v(g - th1, snap)
        tot = t + q
        tot += d
        zero = d < snap
        if zero.any():
            single = _mod_v(np.broadcast_to((th1 - th0) if same_l else (th0 - th1), d.shape).copy(), snap)
            tot = np.where(zero, single, tot)
        best = tot if best is None else np.minimum(best, tot, out=best)
        # CCC on the same pair of circles (only when some pair is close enough)
        h = d * 0.25
        feas = h <= 1.0 + dom
        if not feas.any():
            continue
        np.minimum(h, 1.0, out=h)
        p = np.arcsin(h, out=h, where=feas)  # only where the word exists (far problems: nowhere)
        p *= -2.0
        p += TWO_PI
        if same_l:  # LRL
            t = g - th0
            t += 0.5 * p
            _mod_v(t, snap)
            q = th1 - th0
            q = q - t
        else:  # RLR
            t = th0 - g
            t += 0.5 * p
            _mod_v(t, snap)
            q = th0 - th1
            q = q - t
        q += p
        _mod_v(q, snap)
        _mod_v(p, snap)
        tot = t + p
        tot += q
        np.copyto(tot, np.inf, where=~feas)
        np.minimum(best, tot, out=best)

    # LSR (start left, goal right) and RSL (start right, goal left)
    for (vx, vy), left in ((vlr, True), (vrl, False)):
        d2 = vx * vx
        d2 += vy * vy
        feas = d2 >= 4.0 * (1.0 - dom)
        d2 -= 4.0
        np.maximum(d2, 0.0, out=d2)
        p = np.sqrt(d2, out=d2)
        if left:
            psi = np.arctan2(vy * p + 2.0 * vx, vx * p - 2.0 * vy)
            t = _mod_v(psi - th0, snap)
            q = _mod_v(psi - th1, snap)
        else:
            psi = np.arctan2(vy * p - 2.0 * vx, vx * p + 2.0 * vy)
            t = _mod_v(th0 - psi, snap)
            q = _mod_v(th1 - psi, snap)
        tot = t + q
        tot += p
        np.copyto(tot, np.inf, where=~feas)
        np.minimum(best, tot, out=best)
    return best




def _choose(totals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum over axis 0 and the index of the first word within the tie tolerance."""
    best = totals.min(axis=0)
    idx = np.argmax(totals <= best + _TIE * (best + 1.0), axis=0)
    return best, idx


def c2c_lengths(start, goal, turn_radius) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shortest config-to-config Dubins paths for N problems at once.

    ``start`` and ``goal``: (N, 3) arrays of x, y (metres), theta (radians), either may be a
    single (3,) pose broadcast to all rows; ``turn_radius``: (N,) metres or a scalar.
    Returns ``(lengths (N,), word_index (N,), segment_lengths (N, 3))`` in metres, word indices
    into :data:`WORDS`; segment lengths are >= 0 and follow the word's letters.
    """
    n = 1  # number of problems: from the first argument given as rows
    for arg, ndim in ((start, 2), (goal, 2), (turn_radius, 1)):
        try:
            if np.ndim(arg) == ndim:
                n = int(np.shape(arg)[0])
                break
        except (TypeError, ValueError):  # ragged input: let the validation below name it
            continue
    s = _inputs.batch("start", start, 3, n)
    g = _inputs.batch("goal", goal, 3, n)
    rho = _inputs.batch("turn_radius", turn_radius, None, n)
    if np.any(rho <= 0.0):
        raise ValueError("turn_radius must be > 0")
    th0, th1 = s[:, 2], g[:, 2]
    vll, vrr, vlr, vrl = centre_differences_v(s[:, 0], s[:, 1], th0, g[:, 0], g[:, 1], th1, rho)
    mag = np.maximum(np.abs(s[:, :2]).max(axis=1), np.abs(g[:, :2]).max(axis=1)) / rho
    snap = np.maximum(_SNAP, 16.0 * _EPS * mag)
    dom = np.maximum(_DOMAIN, 16.0 * _EPS * mag)
    totals, segs = _words_vector(vll, vrr, vlr, vrl, th0, th1, segments=True, snap=snap, dom=dom)
    best, idx = _choose(totals)
    cols = np.arange(n)
    seg = segs[idx, :, cols]  # (N, 3)
    seg = np.where(seg > _TINY, seg, 0.0) * rho[:, None]
    lengths = seg.sum(axis=1)
    return lengths, idx, seg
