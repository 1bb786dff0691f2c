"""Fast path of the scalar solver: the plan's first pick, found with pruning, on plain floats.

:func:`solve` returns what the full walk of the plan (``circle._solve_reference``) returns, bit for
bit, whenever the candidate that walk picks first verifies (always seen); otherwise None, and the
caller runs the full walk. It evaluates the same candidates with the same floating-point operations
in the same order as :mod:`._families` (hand-inlined here for speed: each block names the function
it mirrors; the bit-identity tests keep the copies in step), but

* evaluates CSC first (usually the shortest), then CC, then CCC (CCC only where the plan's rule,
  no candidate <= pi*rho, allows it), and keeps only the candidates within the tie threshold of
  the shortest so far instead of a list of all;
* skips a candidate as soon as a partial sum of its segment lengths (a lower bound, in floating
  point too, of the length the family would compute: every piece is >= 0 and rounding is
  monotone) exceeds that threshold: such a candidate can be neither the shortest nor within the
  final threshold, which is never larger than the running one, so the first pick is unchanged;
* verifies only the first pick (plan order among those within the threshold of the shortest).

Frame: the target circle's centre is the origin, x east, y north, metres; headings radians from
+x, counter-clockwise (as in :mod:`._families`).
"""

from __future__ import annotations

import math
from typing import Optional

from . import _families as fam

_sqrt = math.sqrt
_atan2 = math.atan2
_cos = math.cos
_sin = math.sin
_INF = math.inf
_PI = math.pi
_TWO_PI = fam.TWO_PI
_SNAP = fam.ARC_SNAP
_TOL_REL = fam.TOL_REL
_TIE = fam.TIE_REL
_EPS2 = 2.0 * 2.220446049250313e-16  # as in fam.tolerances
_SQ3M = 2.0 - fam.SQRT3  # as in fam.ccc
_SQ3P = 2.0 + fam.SQRT3
_SIGN = fam.CODE_SIGN
_SCALAR = fam.SCALAR

Result = tuple[float, tuple[int, int, int], tuple[float, float, float]]


def _tables(sigmas: tuple[float, ...]) -> tuple:
    """The plan (:func:`._families.plan`) as :func:`solve` walks it: per family, the first output
    ``(slot, sigma, codes)`` of each of its candidates (slot: position in the plan's output list;
    a candidate's later outputs have the same length and later slots, so they are never the first
    pick). Returns the families grouped (empty, arc, cc, csc, ccc), each entry
    (circle index (0: s1 = +1, 1: s1 = -1), s1, second parameter, s1 * it > 0, outputs), CCC
    outputs paired per root."""
    first: dict = {}
    order: list = []
    slot = 0
    for name, params, outputs in fam.plan(sigmas):
        order.append((name, params))
        for i, codes, sigma in outputs:
            first.setdefault((name, params, i), (slot, sigma, codes))
            slot += 1
    groups: dict = {"empty": [], "arc": [], "cc": [], "csc": [], "ccc": []}
    for name, params in order:
        if name == "empty":
            groups[name].append((params[0], first[(name, params, 0)]))
            continue
        s1, p1 = params
        outs = [first[(name, params, i)] for i in range({"arc": 1, "cc": 2, "csc": 4, "ccc": 4}[name])]
        if name == "ccc":  # per root of fam.ccc, its two candidates
            outs = ((outs[0], outs[1]), (outs[2], outs[3]))
        else:
            outs = tuple(outs)
        groups[name].append((0 if s1 > 0 else 1, s1, p1, s1 * p1 > 0, outs))
    return tuple(tuple(groups[k]) for k in ("empty", "arc", "cc", "csc", "ccc"))


_TABLES = {key: _tables(s) for key, s in (("ccw", (1.0,)), ("cw", (-1.0,)), ("either", (1.0, -1.0)))}


def solve(x0: float, y0: float, th0: float, cx: float, cy: float, r: float, rho: float,
          direction: str) -> Optional[Result]:
    """(sigma, codes, segment lengths (m)) of the plan's first pick if it verifies, else None.

    Inputs: start pose (x0, y0 m; th0 rad), circle centre (cx, cy m), radius r (m) and turn radius
    rho (m), finite, r and rho > 0; ``direction`` a key of the plan ("cw", "ccw", "either")."""
    t_empty, t_arc, t_cc, t_csc, t_ccc = _TABLES[direction]
    px = x0 - cx
    py = y0 - cy
    hx = _cos(th0)
    hy = _sin(th0)
    # fam.tolerances (scale, tol; the verification's tolerances at the end)
    d2 = px * px + py * py
    d = _sqrt(d2)
    scale = d if d > r else r
    scale = scale if scale > rho else rho
    rnd = _EPS2 * (abs(x0) + abs(y0) + abs(cx) + abs(cy))
    tol = _TOL_REL * scale + rnd
    snap = _SNAP + 2.0 * tol / rho  # fam.snap_angle
    # fam.context: the start circles (c1x, c1y, R1, power), s1 = +1 and -1 (s1*rho*v = +-(rho*v))
    cr = 2.0 * rho * (hx * py - hy * px)
    rhy = rho * hy
    rhx = rho * hx
    lx = px - rhy
    ly = py + rhx
    rx = px + rhy
    ry = py - rhx
    RL = _sqrt(lx * lx + ly * ly)
    RR = _sqrt(rx * rx + ry * ry)
    circ = ((lx, ly, RL, d2 + cr), (rx, ry, RR, d2 - cr))
    # k = r - s*sigma*rho of the families (and r + s*sigma*rho of family_needed's CC test): one
    # of these two, exactly (the products with s*sigma = +-1 are exact)
    ke = r + rho
    ki = r - rho
    Ke = abs(ke)
    Ki = abs(ki)

    best = _INF  # the shortest candidate so far, and the tie threshold above it
    thr = _INF
    keep: list = []  # candidates within the running threshold: (L, (slot, sigma, codes), segs)
    add = keep.append

    if abs(d - r) <= tol:  # the empty path (circle._solve_reference's on_circle test); rare
        for sg, out in t_empty:
            L, g1, g2, g3 = fam.empty(_SCALAR, px, py, hx, hy, r, sg, tol)[0]
            if L <= thr and L < _INF:
                if L < best:
                    best = L
                    thr = best + _TIE * (best + scale)
                add((L, out, (g1, g2, g3)))
    # single arcs, where a start circle touches the target (family_needed's test); rare
    if abs(RL - Ki) <= tol or abs(RL - Ke) <= tol or abs(RR - Ki) <= tol or abs(RR - Ke) <= tol:
        for ci, s1, sg, plus, outs in t_arc:
            c1x, c1y, R1, _ = circ[ci]
            if not abs(R1 - (Ki if plus else Ke)) <= tol:
                continue
            L, g1, g2, g3 = fam.single_arc(_SCALAR, c1x, c1y, R1, hx, hy, r, rho, s1, sg, tol)[0]
            if L <= thr and L < _INF:
                if L < best:
                    best = L
                    thr = best + _TIE * (best + scale)
                add((L, outs[0], (g1, g2, g3)))

    # CSC. fam.csc_ends: per end (tau, bsg) = (-1, -1), (-1, +1), (+1, -1), (+1, +1) the tangent
    # point b = bsg*m, whether it exists and the last arc arc3 (fam.csc_last, fam.csc_end)
    me = (Ke - rho) * (Ke + rho)
    me = _sqrt(me if me > 0.0 else 0.0)
    ge = _atan2(me, rho)
    mi = (Ki - rho) * (Ki + rho)
    mi = _sqrt(mi if mi > 0.0 else 0.0)
    gi = _atan2(mi, rho)
    xe = Ke >= rho - tol
    xi = Ki >= rho - tol
    nme = -me
    nmi = -mi
    A0 = rho * ge
    A1 = rho * (_TWO_PI - ge)
    A2 = rho * (_PI + gi)
    A3 = rho * (_PI - gi)
    ntol = -tol
    pmin = -2.0 * rho * tol
    rho_sq = rho * rho
    csnap = _SNAP * rho + 2.0 * tol
    for ci, s1, asg, _, outs in t_csc:
        c1x, c1y, _, power = circ[ci]
        # fam.csc_line
        if not power >= pmin:
            continue
        a = asg * _sqrt(power if power > 0.0 else 0.0)
        R1sq = a * a + rho_sq
        sr = s1 * rho
        ux = (a * c1x + sr * c1y) / R1sq
        uy = (a * c1y - sr * c1x) / R1sq
        la = abs(a)
        cs = csnap / (la if la > rho else rho)  # fam.csc_snap
        t = _atan2(s1 * (hx * uy - hy * ux), hx * ux + hy * uy)  # fam.arc_angle
        if t < 0.0:
            t = t + _TWO_PI
        arc1 = rho * (0.0 if t < cs or t > _TWO_PI - cs else t)
        if arc1 > thr:
            continue  # every candidate on this line is at least arc1 long
        # fam.csc_finish of the four ends
        if xe:
            st = nme - a
            if st >= ntol:
                if st <= tol:
                    st = 0.0
                L = arc1 + st + A0
                if L <= thr:
                    if L < best:
                        best = L
                        thr = best + _TIE * (best + scale)
                    add((L, outs[0], (arc1, st, A0)))
            st = me - a
            if st >= ntol:
                if st <= tol:
                    st = 0.0
                L = arc1 + st + A1
                if L <= thr:
                    if L < best:
                        best = L
                        thr = best + _TIE * (best + scale)
                    add((L, outs[1], (arc1, st, A1)))
        if xi:
            st = nmi - a
            if st >= ntol:
                if st <= tol:
                    st = 0.0
                L = arc1 + st + A2
                if L <= thr:
                    if L < best:
                        best = L
                        thr = best + _TIE * (best + scale)
                    add((L, outs[2], (arc1, st, A2)))
            st = mi - a
            if st >= ntol:
                if st <= tol:
                    st = 0.0
                L = arc1 + st + A3
                if L <= thr:
                    if L < best:
                        best = L
                        thr = best + _TIE * (best + scale)
                    add((L, outs[3], (arc1, st, A3)))

    # CC: family_needed's test, then fam.cc (k = r - s2*sigma*rho: ke where s1*sigma = +1)
    rho2 = 2.0 * rho
    tol2 = 2.0 * tol
    tol8 = 8.0 * tol
    rr4 = rho2 * rho2
    snap_hi = _TWO_PI - snap
    cc_e = (ke, Ke, Ke + rho2 + tol, abs(Ke - rho2) - tol)
    cc_i = (ki, Ki, Ki + rho2 + tol, abs(Ki - rho2) - tol)
    for ci, s1, sg, plus, pairs in t_cc:
        k, K, hi, lo = cc_e if plus else cc_i
        c1x, c1y, R1, _ = circ[ci]
        if not (R1 <= hi and R1 >= lo):
            continue
        KR = K + R1
        ysq4 = (rho2 - K + R1) * (rho2 + K - R1) * (KR - rho2) * (KR + rho2)
        R1s = R1 if R1 > 0.0 else 1.0
        if not (K > tol2 and R1 > tol and ysq4 >= -(tol8 * (KR + rho2) ** 3)):
            continue
        ex = c1x / R1s
        ey = c1y / R1s
        den = 2.0 * R1s
        x = (R1 * R1 + K * K - rr4) / den
        y = _sqrt(ysq4 if ysq4 > 0.0 else 0.0) / den
        f = sg if k >= 0.0 else -sg
        s2 = -s1
        xex = x * ex
        yey = y * ey
        xey = x * ey
        yex = y * ex
        # c2 = (x*ex - sgn*y*ey, x*ey + sgn*y*ex) for sgn = +1, -1 (sgn*y*v = +-(y*v) exactly)
        for c2x, c2y, out in ((xex - yey, xey + yex, pairs[0]), (xex + yey, xey - yex, pairs[1])):
            tx = -s1 * (c2y - c1y)
            ty = s1 * (c2x - c1x)
            t = _atan2(s1 * (hx * ty - hy * tx), hx * tx + hy * ty)  # fam.arc_angle
            if t < 0.0:
                t = t + _TWO_PI
            a1 = rho * (0.0 if t < snap or t > snap_hi else t)
            if a1 > thr:
                continue
            bx = -f * c2y
            by = f * c2x
            t = _atan2(s2 * (tx * by - ty * bx), tx * bx + ty * by)
            if t < 0.0:
                t = t + _TWO_PI
            a2 = rho * (0.0 if t < snap or t > snap_hi else t)
            L = a1 + a2
            if L <= thr:
                if L < best:
                    best = L
                    thr = best + _TIE * (best + scale)
                add((L, out, (a1, a2, 0.0)))

    # CCC, only if no candidate so far is <= pi*rho (fam.ccc_floor; decided once, as the plan
    # does); fam.ccc's scalar branch (k = r - s1*sigma*rho: ki where s1*sigma = +1)
    if best > _PI * rho:
        p2 = 16.0 * rho * rho
        q4 = 0.25 * p2
        r4 = 4.0 * rho + tol
        for ci, s1, sg, plus, roots in t_ccc:
            k, K = (ki, Ki) if plus else (ke, Ke)
            c1x, c1y, R1, _ = circ[ci]
            dm = R1 - K
            if not (abs(dm) <= r4 and K > tol2 and R1 > tol):  # (also family_needed's test)
                continue
            dp = R1 + K
            dpr = dp + rho
            delta = (_SQ3M * R1 * R1 + _SQ3P * K * K - q4) * (_SQ3P * R1 * R1 + _SQ3M * K * K - q4)
            if not delta >= -tol * (dp + rho2) ** 2 * dpr:
                continue
            s4 = 4.0 * K * R1
            sq = 4.0 * _sqrt(delta if delta > 0.0 else 0.0)
            R1R1 = R1 * R1
            KK = K * K
            R6K = 6.0 * R1 * K
            dm2 = dm * dm
            dp2 = dp * dp
            bv = p2 - 2.0 * (R1R1 + R6K + KK)
            cv = dm2 * (p2 - dm2)
            bw = -(p2 - 2.0 * (R1R1 - R6K + KK))
            cw = dp2 * (p2 - dp2)
            q = -0.5 * (bv + (sq if bv >= 0.0 else -sq))  # fam._stable_roots
            va = q / 3.0
            vb = cv / q if q != 0.0 else 0.0
            q = -0.5 * (bw + (sq if bw >= 0.0 else -sq))
            wa = q / 3.0
            wb = cw / q if q != 0.0 else 0.0
            rel = tol / dpr
            lo = -rel * s4
            lo2 = -rel * p2
            ex = c1x / R1
            ey = c1y / R1
            f = sg if k >= 0.0 else -sg
            s2 = -s1
            vlo, vhi = (va, vb) if va <= vb else (vb, va)
            wlo, whi = (wa, wb) if wa <= wb else (wb, wa)
            for v, w, pairs in ((vlo, whi, roots[0]), (vhi, wlo, roots[1])):
                if v <= w:  # Newton step on the smaller unknown
                    dz = 6.0 * v + bv
                    step = (3.0 * v * v + bv * v + cv) / dz if dz != 0.0 else 0.0
                    if abs(step) < 1e-6 * (abs(v) + s4):
                        v = v - step
                    w = s4 - v
                else:
                    dz = 6.0 * w + bw
                    step = (3.0 * w * w + bw * w + cw) / dz if dz != 0.0 else 0.0
                    if abs(step) < 1e-6 * (abs(w) + s4):
                        w = w - step
                    v = s4 - w
                if not (v >= lo and w >= lo):
                    continue
                v = v if v > 0.0 else 0.0
                w = w if w > 0.0 else 0.0
                u = dm2 + v
                hsq = 0.25 * (p2 - u)
                if not (hsq >= lo2 and u > 0.0):
                    continue
                hd = _sqrt(hsq if hsq > 0.0 else 0.0)
                # fam._ccc_arcs
                cchi = (w - v) / s4
                schi = 2.0 * _sqrt(v * w) / s4
                dd = _sqrt(u)
                cex = cchi * ex
                sey = schi * ey
                cey = cchi * ey
                sex = schi * ex
                # c3 = K * (cchi*ex - sgn*schi*ey, cchi*ey + sgn*schi*ex), sgn = +1, -1
                for c3x, c3y, sgn, out in ((K * (cex - sey), K * (cey + sex), 1.0, pairs[0]),
                                           (K * (cex + sey), K * (cey - sex), -1.0, pairs[1])):
                    c2x = 0.5 * (c1x + c3x) - sgn * (c3y - c1y) * hd / dd
                    c2y = 0.5 * (c1y + c3y) + sgn * (c3x - c1x) * hd / dd
                    ax = -s1 * (c2y - c1y)
                    ay = s1 * (c2x - c1x)
                    t = _atan2(s1 * (hx * ay - hy * ax), hx * ax + hy * ay)  # fam.arc_angle
                    if t < 0.0:
                        t = t + _TWO_PI
                    a1 = rho * (0.0 if t < snap or t > snap_hi else t)
                    if a1 > thr:
                        continue
                    bx = -s2 * (c3y - c2y)
                    by = s2 * (c3x - c2x)
                    t = _atan2(s2 * (ax * by - ay * bx), ax * bx + ay * by)
                    if t < 0.0:
                        t = t + _TWO_PI
                    a2 = rho * (0.0 if t < snap or t > snap_hi else t)
                    a12 = a1 + a2
                    if a12 > thr:
                        continue
                    gx = -f * c3y
                    gy = f * c3x
                    t = _atan2(s1 * (bx * gy - by * gx), bx * gx + by * gy)
                    if t < 0.0:
                        t = t + _TWO_PI
                    a3 = rho * (0.0 if t < snap or t > snap_hi else t)
                    L = a12 + a3
                    if L <= thr:
                        if L < best:
                            best = L
                            thr = best + _TIE * (best + scale)
                        add((L, out, (a1, a2, a3)))

    # The first pick: the earliest slot within the tie threshold of the shortest.
    thr = best + _TIE * (best + scale)
    pick = None
    first = 1 << 30
    for cand in keep:
        if cand[0] <= thr and cand[0] < _INF and cand[1][0] < first:
            pick = cand
            first = cand[1][0]
    if pick is None:
        return None
    L, (_, sigma, codes), segs = pick
    # fam.integrate
    x = px
    y = py
    th = th0
    c0 = hx
    s0 = hy
    for c, ln in zip(codes, segs):
        s = _SIGN[c]
        if s == 0:
            x = x + ln * c0
            y = y + ln * s0
            th = th + s * ln / rho
        else:
            th = th + s * ln / rho
            c2 = _cos(th)
            s2 = _sin(th)
            x = x + s * rho * (s2 - s0)
            y = y - s * rho * (c2 - c0)
            c0 = c2
            s0 = s2
    # fam.tolerances' verification tolerances, at relax = 1 (VERIFY_RELAX[0])
    vtol = fam.VERIFY_REL * (r if r > rho else rho) + fam.VERIFY_FAR * d + 10.0 * rnd
    htol = 2.0 * snap + 2.0 * tol / r
    if fam.verify(_SCALAR, x, y, th, r, sigma, vtol, htol + 2.0 * snap / r * L):
        return sigma, codes, segs
    return None
