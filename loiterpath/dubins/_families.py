"""Closed-form candidate paths to a circle, one function per family, shared by the scalar and batch
solvers.

Every formula is written once and evaluated either on Python floats (``SCALAR``, built on
:mod:`math`) or on numpy arrays (``VECTOR``); the two give bit-identical results on the same inputs.

Frame: the target circle's centre is the origin, x east, y north, metres; headings are radians from
+x, counter-clockwise. Signs: a turn ``s`` is +1 for L (counter-clockwise), -1 for R; the
circulation ``sigma`` is +1 for "ccw", -1 for "cw". An arc of turn ``s`` ends on the target circle
(radius r) with the heading of circulation ``sigma`` exactly when its centre lies at ``k * P/r`` with
``k = r - s*sigma*rho`` (P the arrival point): ``s*sigma = -1`` is external tangency (|k| = r + rho),
``s*sigma = +1`` internal (|k| = |r - rho|).

A family function returns a list of candidates ``(length, seg1, seg2, seg3)``: segment lengths in
metres in flight order for the family's fixed word (zeros where a piece vanishes) and the total
length, ``inf`` where the candidate does not exist. All candidates returned as finite are real paths
from the start to the circle; the solver keeps the shortest one that verifies. In vector mode a
family may compute a candidate on a subset of its rows only: it then returns it as :class:`Rows`
(the candidate's arrays hold those rows, in order; elsewhere it does not exist).
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi
_atan2 = math.atan2
INF = math.inf
SQRT3 = math.sqrt(3.0)
#: Turn angles (rad) closer to 0 or 2*pi than ARC_SNAP + 2 tol / rho are taken as 0 (a rounded
#: "full loop" where none is meant).
ARC_SNAP = 1e-13
#: Existence tolerance (tangencies, zero straights), relative to the problem's scale (max of
#: |start - centre|, r, rho), on top of the rounding of the start's offset from the centre. Kept at
#: rounding level: near tangent circles lengths are not Lipschitz in the geometry, so a loose
#: tolerance would admit near-miss "paths" measurably shorter than any real one.
TOL_REL = 64.0 * 2.220446049250313e-16
#: A verified path must end this close to the circle (relative to the circle's size, max(r, rho))
#: with the right heading ...
VERIFY_REL = 1e-9
#: ... plus this fraction of the start's distance from the centre: the scale of the circle sets
#: the tolerance, not that of the distance (1e-9 of 4e5 m would pass paths 0.4 r off a 1 mm circle),
#: with room for the rounding of a straight that long (~eps * distance).
VERIFY_FAR = 1e-12
#: When no candidate verifies, a problem whose scale exceeds this many times its smaller radius
#: is reported as ill-conditioned (ValueError); below, it is an internal error (RuntimeError).
ILL_CONDITIONED = 1e6
#: Verification passes: the tolerances above, then (only if no candidate passed) 1000 times them.
VERIFY_RELAX = (1.0, 1e3)
#: Candidates within this relative length of the shortest tie; the earliest family wins.
TIE_REL = 1e-12
#: A CCC candidate whose middle turn b is clearly not reflex, sin(b) > REFLEX_SLACK / 4 with
#: b < pi, is dropped: the middle arc of an optimal CCC path exceeds pi (Dubins 1957), so such a
#: candidate is never the shortest. Tested on the junction headings a, b (|a| = |b| = 2 rho) as
#: s2 * cross(a, b) > REFLEX_SLACK * rho^2: b in (0.01, pi - 0.01) rad. Near pi, where a
#: root's two middle circles meet, and near 0, where a CCC approaches a CSC whose straight
#: vanishes (its excess over that CSC shrinks like b^3), nothing is dropped.
REFLEX_SLACK = 0.04


class _ScalarOps:
    """Float operations (math module)."""

    scalar = True
    sqrt = staticmethod(math.sqrt)
    atan2 = staticmethod(math.atan2)
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    @staticmethod
    def pos(x):
        return x if x > 0.0 else 0.0

    @staticmethod
    def wrap(a, snap):
        if a < 0.0:
            a = a + TWO_PI
        return 0.0 if a < snap or a > TWO_PI - snap else a


class _VectorOps:
    """Array operations (numpy), same semantics as :class:`_ScalarOps` element by element."""

    scalar = False
    sqrt = staticmethod(np.sqrt)
    atan2 = staticmethod(np.arctan2)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    where = staticmethod(np.where)

    @staticmethod
    def pos(x):
        return np.where(x > 0.0, x, 0.0)

    @staticmethod
    def wrap(a, snap):
        """In place on ``a`` (a temporary of the caller's). Branch-free: adding 0.0 or 2*pi, then
        scaling by 1 or 0, gives the same floats as the masked forms (no -0.0 survives the add)."""
        a += (a < 0.0) * TWO_PI
        a *= ~((a < snap) | (a > TWO_PI - snap))
        return a


SCALAR = _ScalarOps()
VECTOR = _VectorOps()


def _take(ok, arrays):
    """Vector mode: (indices where ``ok``, the arrays restricted to them); scalars pass through.
    Where ``ok`` holds everywhere: (None, the arrays as they are)."""
    idx = np.flatnonzero(ok)
    if idx.size == ok.shape[0]:
        return None, list(arrays)
    return idx, [a[idx] if isinstance(a, np.ndarray) and a.ndim else a for a in arrays]


class Rows(tuple):
    """Vector mode: a candidate (length, seg1, seg2, seg3) computed on the rows ``idx`` only (it
    does not exist, length inf, on the other rows)."""

    idx: np.ndarray

    def __new__(cls, idx, cand):
        self = super().__new__(cls, cand)
        self.idx = idx
        return self


def _put(idx, n, cands):
    """Vector mode: candidates computed on the rows ``idx`` of n (None: all), as :class:`Rows`."""
    if idx is None:
        return list(cands)
    return [Rows(idx, cand) for cand in cands]


def arc_angle(ops, s, ax, ay, bx, by, snap):
    """Turn angle in [0, 2*pi) from heading vector a to heading vector b turning ``s``; results
    within ``snap`` (rad) of 0 or 2*pi are snapped to 0."""
    if ops.scalar:  # ops.wrap(math.atan2(...), snap), inline
        a = _atan2(s * (ax * by - ay * bx), ax * bx + ay * by)
        if a < 0.0:
            a = a + TWO_PI
        return 0.0 if a < snap or a > TWO_PI - snap else a
    # the same arithmetic with fewer temporaries (s is +-1: the product is exact)
    cr = np.multiply(ax, by)
    cr -= ay * bx
    if s != 1.0:
        cr *= s
    dt = np.multiply(ax, bx)
    dt += ay * by
    return ops.wrap(np.arctan2(cr, dt, out=cr), snap)


def snap_angle(tol, rho):
    """Angle (rad) below which a turn is rounding: ARC_SNAP + 2 tol / rho."""
    return ARC_SNAP + 2.0 * tol / rho


def csc_snap(tol, rho, lever):
    """Snap angle (rad) of a CSC path's first arc: :func:`snap_angle` scaled by rho / ``lever``,
    ``lever`` = max(rho, |a|) (|a| the distance along the straight to its tangent point). The first
    arc tilts the whole straight, so far from the circle (1e7 turn radii) a real first arc of
    ~1e-8 rad must be kept (snapping it moves the arrival point by ``lever`` times it, 14 radii in
    one fuzzed case), while the rounding of the tangent direction is only ~tol / lever."""
    return (ARC_SNAP * rho + 2.0 * tol) / lever


def turn_center(px, py, hx, hy, rho, s):
    """Centre of the turn circle of sign ``s`` through (px, py) with heading vector (hx, hy)."""
    return px - s * rho * hy, py + s * rho * hx


def empty(ops, px, py, hx, hy, r, sigma, tol):
    """The empty path: the start is on the circle with the tangent heading of ``sigma``."""
    d = ops.sqrt(px * px + py * py)
    ds = ops.where(d > 0.0, d, 1.0)
    ex = hx + sigma * py / ds
    ey = hy - sigma * px / ds
    ok = (abs(d - r) <= tol) & (ex * ex + ey * ey <= (tol / r) ** 2) & (d > 0.0)
    return [(ops.where(ok, 0.0, INF), 0.0, 0.0, 0.0)]


def single_arc(ops, c1x, c1y, R1, hx, hy, r, rho, s, sigma, tol):
    """One arc of turn ``s``: its circle must touch the target circle (|c1| = |k|)."""
    k = r - s * sigma * rho
    K = abs(k)
    ok = (abs(R1 - K) <= tol) & (K > 2.0 * tol)
    if ops.scalar and not ok:
        return [(INF, 0.0, 0.0, 0.0)]
    R1s = ops.where(ok, R1, 1.0)
    f = ops.where(k >= 0.0, sigma, -sigma)
    ex = c1x / R1s
    ey = c1y / R1s
    a = rho * arc_angle(ops, s, hx, hy, -f * ey, f * ex, snap_angle(tol, rho))
    return [(ops.where(ok, a, INF), a, 0.0, 0.0)]


def csc_line(ops, c1x, c1y, power, hx, hy, rho, s1, asg, tol):
    """First arc (turn ``s1``) onto one of the two lines through the origin tangent to its circle.

    ``power`` = |c1|^2 - rho^2 is the origin's power with respect to the start circle (from
    :func:`context`, free of the cancellation of |c1|^2 - rho^2 when the origin is near the circle).
    Returns (ok, a, arc1): ``a`` = +-sqrt(power) is the signed position (m) of the tangent point
    along the line, ``arc1`` the first arc's length (m)."""
    ok = power >= -2.0 * rho * tol
    a = asg * ops.sqrt(ops.pos(power))
    R1sq = a * a + rho * rho
    ux = (a * c1x + s1 * rho * c1y) / R1sq
    uy = (a * c1y - s1 * rho * c1x) / R1sq
    la = abs(a)
    lever = ops.where(la > rho, la, rho)
    return ok, a, rho * arc_angle(ops, s1, hx, hy, ux, uy, csc_snap(tol, rho, lever))


def csc_last(ops, r, rho, tau):
    """(K, m, g) of the last arc of a CSC path with tangency ``tau`` (-1 external, +1 internal):
    its centre's distance K from the origin, m = sqrt(K^2 - rho^2) and g = arccos(rho / K)."""
    K = abs(r - tau * rho)
    m = ops.sqrt(ops.pos((K - rho) * (K + rho)))
    return K, m, ops.atan2(m, rho)


def csc_end(ops, rho, last, tau, bsg, tol):
    """The parts of a CSC candidate that depend on (tau, bsg) and the problem only, not on the
    first arc: (b, exists, arc3). ``last`` is :func:`csc_last` for ``tau``; ``bsg`` picks the last
    arc's tangent point b = +-m on the line; the last arc's angle is a constant of (tau, bsg)."""
    K, m, g = last
    if tau < 0:
        ang = g if bsg < 0 else TWO_PI - g
    else:
        ang = math.pi - g if bsg > 0 else math.pi + g
    return bsg * m, K >= rho - tol, rho * ang


def csc_finish(ops, ok, a, arc1, end, tol):
    """Straight along the line, then the last arc tangent to the line and to the target circle;
    ``end`` is :func:`csc_end`."""
    b, exists, arc3 = end
    straight = b - a
    if ops.scalar:
        if not (ok and straight >= -tol and exists):
            return (INF, 0.0, 0.0, 0.0)
        if straight <= tol:
            straight = 0.0
        return (arc1 + straight + arc3, arc1, straight, arc3)
    ok = ok & (straight >= -tol) & exists
    np.copyto(straight, 0.0, where=~(straight > tol))
    return (ops.where(ok, arc1 + straight + arc3, INF), arc1, straight, arc3)


def csc_ends(ops, r, rho, tol):
    """:func:`csc_end` of the four CSC candidates, in their order (tau -1, +1; b -m, +m)."""
    out = []
    for tau in (-1.0, 1.0):
        last = csc_last(ops, r, rho, tau)
        out.append(csc_end(ops, rho, last, tau, -1.0, tol))
        out.append(csc_end(ops, rho, last, tau, 1.0, tol))
    return tuple(out)


def cc(ops, c1x, c1y, R1, hx, hy, r, rho, s1, sigma, tol):
    """Two arcs s1, -s1; the second circle's centre is at 2*rho from the first's and at |k| from the
    origin (a circle-circle intersection: two candidates)."""
    s2 = -s1
    k = r - s2 * sigma * rho
    K = abs(k)
    t = 2.0 * rho
    ysq4 = (t - K + R1) * (t + K - R1) * (K + R1 - t) * (K + R1 + t)
    R1s = ops.where(R1 > 0.0, R1, 1.0)
    lim = 8.0 * tol * (R1 + K + t) ** 3
    ok = (K > 2.0 * tol) & (R1 > tol) & (ysq4 >= -lim)
    if ops.scalar and not ok:
        return [(INF, 0.0, 0.0, 0.0)] * 2
    ex = c1x / R1s
    ey = c1y / R1s
    x = (R1 * R1 + K * K - t * t) / (2.0 * R1s)
    y = ops.sqrt(ops.pos(ysq4)) / (2.0 * R1s)
    f = ops.where(k >= 0.0, sigma, -sigma)
    snap = snap_angle(tol, rho)
    if not ops.scalar:
        idx, (x, y, ex, ey, c1x, c1y, hx, hy, f, rho, snap) = _take(
            ok, (x, y, ex, ey, c1x, c1y, hx, hy, f, rho, snap))
    out = []
    for sg in (1.0, -1.0):
        c2x = x * ex - sg * y * ey
        c2y = x * ey + sg * y * ex
        tx = -s1 * (c2y - c1y)
        ty = s1 * (c2x - c1x)
        a1 = rho * arc_angle(ops, s1, hx, hy, tx, ty, snap)
        a2 = rho * arc_angle(ops, s2, tx, ty, -f * c2y, f * c2x, snap)
        out.append((a1 + a2, a1, a2, 0.0))
    return out if ops.scalar else _put(idx, ok.shape[0], out)


def _stable_roots(ops, b, c, sq):
    """Both roots (unordered) of 3 z^2 + b z + c = 0 given sq = sqrt(discriminant)."""
    q = -0.5 * (b + ops.where(b >= 0.0, sq, -sq))
    if ops.scalar:
        return q / 3.0, (c / q if q != 0.0 else 0.0)
    qs = ops.where(q != 0.0, q, 1.0)
    return q / 3.0, ops.where(q != 0.0, c / qs, 0.0)


def ccc(ops, c1x, c1y, R1, hx, hy, r, rho, s1, sigma, tol):
    """Three arcs s1, -s1, s1 whose junctions are collinear with the origin.

    With c1 at distance R1 from the origin and c3 = K (cos chi, sin chi) in c1's frame, the relation
    cross(c1, c3)^2 + D^4/16 - rho^2 D^2 = 0 (D = |c3 - c1|) is quadratic in D^2. It is solved in
    the shifted unknowns v = D^2 - (R1-K)^2 = 4 K R1 sin^2(chi/2) and w = (R1+K)^2 - D^2 =
    4 K R1 cos^2(chi/2), each from its own quadratic (so a small one is accurate), polished by one
    Newton step; chi is +-. Four candidates, less those whose middle turn is clearly below pi
    (:data:`REFLEX_SLACK`). (In this frame the quartic of the paper's appendix, in
    t = tan(chi/2), is biquadratic, so no general quartic solver is needed; its printed
    coefficients are wrong, this relation was re-derived and checked symbolically.) For each root
    the middle circle is the one making the junctions collinear with the origin:
    2 cross(c1, c3) = sign * |c3 - c1| * sqrt(4 rho^2 - |c3 - c1|^2 / 4)."""
    s2 = -s1
    k = r - s1 * sigma * rho
    K = abs(k)
    p2 = 16.0 * rho * rho
    dm = R1 - K
    dp = R1 + K
    s4 = 4.0 * K * R1
    delta = ((2.0 - SQRT3) * R1 * R1 + (2.0 + SQRT3) * K * K - 0.25 * p2) * (
        (2.0 + SQRT3) * R1 * R1 + (2.0 - SQRT3) * K * K - 0.25 * p2
    )
    scale2 = (R1 + K + 2.0 * rho) ** 2
    ok = (K > 2.0 * tol) & (R1 > tol) & (delta >= -tol * scale2 * (R1 + K + rho))
    ok = ok & (abs(dm) <= 4.0 * rho + tol)
    if ops.scalar and not ok:
        return [(INF, 0.0, 0.0, 0.0)] * 4
    sq = 4.0 * ops.sqrt(ops.pos(delta))
    bv = p2 - 2.0 * (R1 * R1 + 6.0 * R1 * K + K * K)
    cv = dm * dm * (p2 - dm * dm)
    bw = -(p2 - 2.0 * (R1 * R1 - 6.0 * R1 * K + K * K))
    cw = dp * dp * (p2 - dp * dp)
    va, vb = _stable_roots(ops, bv, cv, sq)
    wa, wb = _stable_roots(ops, bw, cw, sq)
    rel = tol / (R1 + K + rho)
    snap = snap_angle(tol, rho)
    if ops.scalar:  # the same arithmetic as below, with Python branches instead of where()
        ex = c1x / R1
        ey = c1y / R1
        f = sigma if k >= 0.0 else -sigma
        pairs = []
        vlo, vhi = (va, vb) if va <= vb else (vb, va)
        wlo, whi = (wa, wb) if wa <= wb else (wb, wa)
        for v, w in ((vlo, whi), (vhi, wlo)):
            use_v = v <= w
            z, bz, cz = (v, bv, cv) if use_v else (w, bw, cw)
            dz = 6.0 * z + bz
            step = (3.0 * z * z + bz * z + cz) / dz if dz != 0.0 else 0.0
            if abs(step) < 1e-6 * (abs(z) + s4):
                z = z - step
            v, w = (z, s4 - z) if use_v else (s4 - z, z)
            if not (v >= -rel * s4 and w >= -rel * s4):
                pairs += _NONE2
                continue
            v = v if v > 0.0 else 0.0
            w = w if w > 0.0 else 0.0
            u = dm * dm + v
            hsq = 0.25 * (p2 - u)
            if not (hsq >= -rel * p2 and u > 0.0):
                pairs += _NONE2
                continue
            hh = ops.sqrt(hsq if hsq > 0.0 else 0.0)
            pairs += _ccc_arcs(ops, s1, K, (w - v) / s4, 2.0 * ops.sqrt(v * w) / s4, ex, ey, c1x, c1y,
                               hh, ops.sqrt(u), hx, hy, f, rho, snap)
        return pairs
    vlo = ops.where(va <= vb, va, vb)
    vhi = ops.where(va <= vb, vb, va)
    wlo = ops.where(wa <= wb, wa, wb)
    whi = ops.where(wa <= wb, wb, wa)
    R1s = ops.where(R1 > 0.0, R1, 1.0)
    ex = c1x / R1s
    ey = c1y / R1s
    f = ops.where(k >= 0.0, sigma, -sigma)
    s4s = ops.where(s4 > 0.0, s4, 1.0)
    out = []
    for v, w in ((vlo, whi), (vhi, wlo)):
        use_v = v <= w
        # Newton step on the accurate (smaller) unknown, each on its own quadratic.
        z = ops.where(use_v, v, w)
        bz = ops.where(use_v, bv, bw)
        cz = ops.where(use_v, cv, cw)
        dz = 6.0 * z + bz
        step = ops.where(dz != 0.0, (3.0 * z * z + bz * z + cz) / ops.where(dz != 0.0, dz, 1.0), 0.0)
        z = ops.where(abs(step) < 1e-6 * (abs(z) + s4), z - step, z)
        v = ops.where(use_v, z, s4 - z)
        w = ops.where(use_v, s4 - z, z)
        okr = ok & (v >= -rel * s4s) & (w >= -rel * s4s)
        v = ops.pos(v)
        w = ops.pos(w)
        u = dm * dm + v
        hsq = 0.25 * (p2 - u)
        okr = okr & (hsq >= -rel * p2) & (u > 0.0)
        hh = ops.sqrt(ops.pos(hsq))
        dd = ops.sqrt(ops.where(u > 0.0, u, 1.0))
        cchi = (w - v) / s4s
        schi = 2.0 * ops.sqrt(v * w) / s4s
        idx, args = _take(okr, (K, cchi, schi, ex, ey, c1x, c1y, hh, dd, hx, hy, f, rho, snap))
        out += _put(idx, okr.shape[0], _ccc_arcs(ops, s1, *args))
    return out


def _ccc_arcs(ops, s1, K, cchi, schi, ex, ey, c1x, c1y, hh, dd, hx, hy, f, rho, snap):
    """The two CCC candidates (c3 at +-chi) of one root: the collinear middle circle and arcs; a
    candidate whose middle turn is clearly below pi does not exist (:data:`REFLEX_SLACK`)."""
    s2 = -s1
    slack = REFLEX_SLACK * (rho * rho)
    out = []
    for sg in (1.0, -1.0):
        c3x = K * (cchi * ex - sg * schi * ey)
        c3y = K * (cchi * ey + sg * schi * ex)
        wx = c3x - c1x
        wy = c3y - c1y
        c2x = 0.5 * (c1x + c3x) - sg * wy * hh / dd
        c2y = 0.5 * (c1y + c3y) + sg * wx * hh / dd
        ax = -s1 * (c2y - c1y)
        ay = s1 * (c2x - c1x)
        bx = -s2 * (c3y - c2y)
        by = s2 * (c3x - c2x)
        drop = s2 * (ax * by - ay * bx) > slack
        if ops.scalar and drop:
            out.append((INF, 0.0, 0.0, 0.0))
            continue
        a1 = rho * arc_angle(ops, s1, hx, hy, ax, ay, snap)
        a2 = rho * arc_angle(ops, s2, ax, ay, bx, by, snap)
        a3 = rho * arc_angle(ops, s1, bx, by, -f * c3y, f * c3x, snap)
        out.append((ops.where(drop, INF, a1 + a2 + a3), a1, a2, a3))
    return out


def integrate(ops, px, py, th, rho, kinds, lengths):
    """End pose (x, y, theta) after segments of turn signs ``kinds`` (+1 L, -1 R, 0 S) and
    ``lengths`` (m) from (px, py, th)."""
    x, y = px, py
    c0 = ops.cos(th)
    s0 = ops.sin(th)
    if ops.scalar:
        for s, ln in zip(kinds, lengths):
            if s == 0:
                x = x + ln * c0
                y = y + ln * s0
                th = th + s * ln / rho
            else:
                th = th + s * ln / rho
                c2 = ops.cos(th)
                s2 = ops.sin(th)
                x = x + s * rho * (s2 - s0)
                y = y - s * rho * (c2 - c0)
                c0, s0 = c2, s2
        return x, y, th
    for s, ln in zip(kinds, lengths):
        straight = s == 0
        turn = ~straight
        ks = ops.where(straight, 1.0, s)
        th = th + s * ln / rho
        c2 = c0.copy()  # cos / sin of the new heading only where it turns
        np.cos(th, out=c2, where=turn)
        s2 = s0.copy()
        np.sin(th, out=s2, where=turn)
        x = ops.where(straight, x + ln * c0, x + ks * rho * (s2 - s0))
        y = ops.where(straight, y + ln * s0, y - ks * rho * (c2 - c0))
        c0, s0 = c2, s2
    return x, y, th


def verify(ops, x, y, th, r, sigma, tol, htol):
    """True where (x, y, th) is on the circle (within ``tol`` m) with the tangent heading of
    ``sigma`` (within ``htol`` rad)."""
    d = ops.sqrt(x * x + y * y)
    ds = ops.where(d > 0.0, d, 1.0)
    ex = ops.cos(th) + sigma * y / ds
    ey = ops.sin(th) - sigma * x / ds
    return (abs(d - r) <= tol) & (ex * ex + ey * ey <= htol * htol)


# --------------------------------------------------------------------------------------------
# The canonical candidate list (same order for the scalar and the batch solver: on a tie the
# earliest slot wins, so simpler words are preferred).

#: Segment codes: 0 none, 1 L, 2 R, 3 S; ``CODE_SIGN`` maps them to turn signs.
CODE_SIGN = (0.0, 1.0, -1.0, 0.0)
CODE_KIND = ("", "L", "R", "S")


def _code(s: float) -> int:
    return 1 if s > 0 else 2


def plan(sigmas: tuple[float, ...]) -> list[tuple]:
    """Families to evaluate, in order: (name, params, outputs); ``outputs`` lists, for each
    candidate slot, (index into the family's candidates, segment codes, sigma). A CSC family's
    candidates depend on sigma only through tau = s3*sigma, so one evaluation serves both
    circulations (with last arcs of opposite turns)."""
    out: list[tuple] = []
    for sg in sigmas:
        out.append(("empty", (sg,), [(0, (0, 0, 0), sg)]))
    for sg in sigmas:
        for s in (1.0, -1.0):
            out.append(("arc", (s, sg), [(0, (_code(s), 0, 0), sg)]))
    for sg in sigmas:
        for s1 in (1.0, -1.0):
            out.append(("cc", (s1, sg), [(i, (_code(s1), _code(-s1), 0), sg) for i in range(2)]))
    for s1 in (1.0, -1.0):
        for asg in (1.0, -1.0):
            outs = [(2 * j + i, (_code(s1), 3, _code(tau * sg)), sg)
                    for j, tau in enumerate((-1.0, 1.0)) for i in range(2) for sg in sigmas]
            out.append(("csc", (s1, asg), outs))
    for sg in sigmas:
        for s1 in (1.0, -1.0):
            out.append(("ccc", (s1, sg), [(i, (_code(s1), _code(-s1), _code(s1)), sg) for i in range(4)]))
    return out


def ccc_floor(rho):
    """A CCC path can only be optimal if longer than pi*rho: it is then also a shortest path to
    its own arrival pose, and the middle arc of an optimal CCC Dubins path exceeds pi (Dubins,
    1957). The solvers skip CCC when a shorter candidate is already known."""
    return math.pi * rho


def family_needed(name: str, params: tuple, R1, r, rho, tol):
    """Necessary condition (bool array) for a family to have any candidate, or None: used by the
    batch solver to skip rows, never to decide optimality."""
    if name == "cc":
        K = abs(r + params[0] * params[1] * rho)
        return (R1 <= K + 2.0 * rho + tol) & (R1 >= abs(K - 2.0 * rho) - tol)
    if name == "ccc":
        K = abs(r - params[0] * params[1] * rho)
        return abs(R1 - K) <= 4.0 * rho + tol
    if name == "arc":
        K = abs(r - params[0] * params[1] * rho)
        return abs(R1 - K) <= tol
    return None


def evaluate(ops, name: str, params: tuple, ctx: dict) -> list[tuple]:
    """Candidates of one family; ``ctx`` holds px, py, hx, hy, r, rho, tol and per turn sign s
    the start circle ("c1", s) -> (c1x, c1y, R1); CSC partial results are cached in it."""
    hx, hy, r, rho, tol = ctx["hx"], ctx["hy"], ctx["r"], ctx["rho"], ctx["tol"]
    if name == "csc":
        s1, asg = params
        c1x, c1y, _ = ctx[("c1", s1)]
        ok, a, arc1 = csc_line(ops, c1x, c1y, ctx[("power", s1)], hx, hy, rho, s1, asg, tol)
        if ops.scalar and not ok:
            return _NONE4
        ends = ctx.get("csc_ends")
        if ends is None:
            ends = csc_ends(ops, r, rho, tol)
            ctx["csc_ends"] = ends
        return [csc_finish(ops, ok, a, arc1, end, tol) for end in ends]
    if name == "empty":
        return empty(ops, ctx["px"], ctx["py"], hx, hy, r, params[0], tol)
    s1, sigma = params
    c1x, c1y, R1 = ctx[("c1", s1)]
    if name == "arc":
        return single_arc(ops, c1x, c1y, R1, hx, hy, r, rho, s1, sigma, tol)
    if name == "cc":
        return cc(ops, c1x, c1y, R1, hx, hy, r, rho, s1, sigma, tol)
    return ccc(ops, c1x, c1y, R1, hx, hy, r, rho, s1, sigma, tol)


_NONE4 = [(INF, 0.0, 0.0, 0.0)] * 4
_NONE2 = [(INF, 0.0, 0.0, 0.0)] * 2


def context(ops, px, py, hx, hy, r, rho, tol) -> dict:
    """The shared per-problem quantities: the start circles of both turn signs, ("c1", s) ->
    (c1x, c1y, |c1|), and the origin's power with respect to them, ("power", s)."""
    ctx = {"px": px, "py": py, "hx": hx, "hy": hy, "r": r, "rho": rho, "tol": tol}
    d2 = px * px + py * py
    cr = 2.0 * rho * (hx * py - hy * px)
    for s in (1.0, -1.0):
        c1x, c1y = turn_center(px, py, hx, hy, rho, s)
        ctx[("c1", s)] = (c1x, c1y, ops.sqrt(c1x * c1x + c1y * c1y))
        ctx[("power", s)] = d2 + s * cr  # |c1|^2 - rho^2 with |(hx, hy)| = 1
    return ctx


def tolerances(ops, x0, y0, cx, cy, px, py, r, rho):
    """(scale, tol, vtol, htol, hslope): problem scale (m), construction and verification
    tolerances (m), including the rounding of the translation to the circle's frame, and the
    verification's heading tolerance htol + hslope * length (rad; a turn snapped to 0 by up to
    :func:`snap_angle` tilts everything after it, and the lever arm moves the arrival point)."""
    d = ops.sqrt(px * px + py * py)
    scale = ops.where(d > r, d, r)
    scale = ops.where(scale > rho, scale, rho)
    mag = abs(x0) + abs(y0) + abs(cx) + abs(cy)
    rnd = 2.0 * 2.220446049250313e-16 * mag
    tol = TOL_REL * scale + rnd
    snap = snap_angle(tol, rho)
    size = ops.where(r > rho, r, rho)
    vtol = VERIFY_REL * size + VERIFY_FAR * d + 10.0 * rnd
    return scale, tol, vtol, 2.0 * snap + 2.0 * tol / r, 2.0 * snap / r


def unverified(ratio: float) -> Exception:
    """The error to raise when no candidate verifies, for a problem whose scale is ``ratio`` times
    its smaller radius (never seen: fuzzing up to 1e22 radii finds none)."""
    if ratio > ILL_CONDITIONED:
        return ValueError(f"ill-conditioned problem: its scale (start distance, radius, turn_radius) is "
                          f"{ratio:.3g} times min(radius, turn_radius), beyond double precision")
    return RuntimeError("no candidate path verified (internal error); please report the inputs")
