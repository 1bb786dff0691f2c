"""Fast path of the scalar solver: the plan's first pick, found with pruning, on plain floats.

:func:`solve` returns what the full walk of the plan (``circle._solve_reference``) returns, bit for
bit, whenever the candidate that walk picks first verifies (always seen); otherwise it declines,
and the caller runs the full walk. It evaluates the same candidates with the same floating-point
operations in the same order as :mod:`._families` (hand-inlined here for speed: each block names the
function it mirrors; the bit-identity tests keep the copies in step), but

* evaluates CSC first (usually the shortest), then CC, then CCC (CCC only where the plan's rule,
  no candidate <= pi*rho, allows it), and keeps only the candidates within the tie threshold of
  the shortest so far instead of a list of all;
* skips a candidate as soon as a partial sum of its segment lengths (a lower bound, in floating
  point too, of the length the family would compute: every piece is >= 0 and rounding is
  monotone) exceeds that threshold: such a candidate can be neither the shortest nor within the
  final threshold, which is never larger than the running one, so the first pick is unchanged;
* when compiled (:data:`BOUNDS`), computes a turn with atan2 only for a candidate that its lower
  bound cannot rule out: bounds from a polynomial within :data:`ATAN_ERR` of atan2
  (:func:`_arc_bounds`), valid in floating point for the same reason. The CSC lines are bounded
  all four first, and the least upper bound caps the threshold before any is computed; the last
  arcs' atan2 is taken only for an end that needs it. Interpreted, the C library's atan2 is
  cheaper than the polynomial, and these bounds are skipped;
* verifies only the first pick (plan order among those within the threshold of the shortest).

A CCC candidate whose middle turn is clearly below pi does not exist for the families either
(:data:`._families.REFLEX_SLACK`), so the kernel drops it before bounding it. Compiled, it also
skips a whole CCC root when the reflex middle turn that the root's kept candidates must have
(2 pi minus the angle of its circles' triangle, bounded without atan2) exceeds the threshold.

:func:`solve` is written for numba's nopython mode and, with numba installed, compiled (see
:mod:`._jit`; ``LOITERPATH_NO_JIT=1`` keeps it interpreted); the compiled and interpreted kernels
give the same floats, bit for bit. So it takes the plan and :mod:`._families`' constants as
arguments (:data:`TABLES`) and returns ``(slot, seg1, seg2, seg3)``: the plan slot of the pick
(:data:`SLOTS` maps it to its sigma and codes) and its segment lengths (m), or slot
:data:`DECLINED`; its candidates go in a scratch buffer (:data:`KEEP_SIZE` floats, an array when
compiled, a list when interpreted: :func:`interpreted`). :func:`first_pick` is the Python entry;
:func:`solve_rows` the batch's row loop, which also drops zero-length pieces.

Frame: the target circle's centre is the origin, x east, y north, metres; headings radians from
+x, counter-clockwise (as in :mod:`._families`).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from . import _families as fam
from . import _jit

_sqrt = math.sqrt
_atan2 = math.atan2
_cos = math.cos
_sin = math.sin
_pow = math.pow  # x ** y of the original formulas; the exponent comes from the constants (below)
_INF = math.inf
_PI = math.pi
_EPS2 = 2.0 * 2.220446049250313e-16  # as in fam.tolerances

Result = tuple[float, tuple[int, int, int], tuple[float, float, float]]

#: Slot returned when the first pick does not verify (or there is no candidate).
DECLINED = -1
#: Slot returned by the compiled entries for a problem outside :func:`_in_range`.
OUT_OF_RANGE = -2
#: Group of a family in the kernel's tables, in the kernel's evaluation order.
_GROUPS = ("empty", "arc", "csc", "cc", "ccc")
#: atan(z) ~ z * P(z*z) on [0, 1], P's coefficients (lowest first): a weighted least-squares fit
#: whose error is at most 2.5e-7 rad (tests measure it on a dense grid) ...
_ATAN_POLY = (0.9999961115136375, -0.33317367943842513, 0.19807814601280763, -0.1323333854149209,
              0.0796236091043945, -0.033604166816711106, 0.006811775806493933)
#: ... and the bound :func:`_arc_bounds` assumes (rad): four times that, which also covers rounding.
ATAN_ERR = 1e-6
#: The kernel's estimate of the angle at a CCC root's middle circle, 2 _angle(dd / 2, hd), is within
#: PHI_ERR (rad) of the angle of the triangle the candidates' arcs are computed from: twice
#: ATAN_ERR, and 1e-9 for that triangle's rounding (below 1e-12 while K + R1 <= ROOT_GUARD rho).
PHI_ERR = 2.0 * ATAN_ERR + 1e-9
#: The root bound is used only for circles within this many turn radii of the centre (see PHI_ERR).
ROOT_GUARD = 1e3


def reflex_phi(slack: float) -> float:
    """Angle (rad) beyond which a CCC root's non-reflex candidate is surely dropped: its middle turn
    phi then has sin(phi) > slack / 4 (``fam.REFLEX_SLACK``) with a 10 % margin, and it stays so
    within the errors (:data:`PHI_ERR`) of the kernel's estimate of phi."""
    return 1.1 * math.asin(slack / 4.0) + PHI_ERR


#: The constants :func:`solve` reads (an argument, so a compiled kernel cached on disk never sees
#: stale values of :mod:`._families`): 2 pi, ARC_SNAP, TOL_REL, TIE_REL, SQRT3, VERIFY_REL,
#: VERIFY_FAR, the exponents 2 and 3 of the original ``**`` (as data, LLVM cannot rewrite
#: pow(x, 2.0) into x * x, which differs from the C library's pow in ~0.1% of cases), REFLEX_SLACK,
#: and :func:`reflex_phi` of it.
CONSTS = (fam.TWO_PI, fam.ARC_SNAP, fam.TOL_REL, fam.TIE_REL, fam.SQRT3, fam.VERIFY_REL, fam.VERIFY_FAR,
          2.0, 3.0, fam.REFLEX_SLACK, reflex_phi(fam.REFLEX_SLACK))


def _tables(sigmas: tuple[float, ...]) -> tuple[tuple, tuple, tuple]:
    """The plan (:func:`._families.plan`) as :func:`solve` walks it: (fams, outs, slots).

    ``fams`` (5 x 4 x 6,) ints, flat (row-major: the kernel indexes plain numbers, no views): per
    group of :data:`_GROUPS` up to 4 families, each (s1, p, the first slot of each of its
    candidates (-1 pads)); s1 = 0 ends a group; p is the second parameter (sigma, or asg for
    CSC); for "empty", s1 = 1 and p = sigma. A candidate's first output is the only one that can
    be the first pick (its later outputs have the same length and later slots). CCC candidates
    come in pairs per root. ``outs`` (M x 4,) floats, flat: per slot its sigma and the turn signs
    of its three codes; ``slots`` (M,): per slot (sigma, codes)."""
    groups: dict = {name: [] for name in _GROUPS}
    outs: list = []
    slots: list = []
    for name, params, outputs in fam.plan(sigmas):
        first: dict = {}
        for i, codes, sigma in outputs:
            first.setdefault(i, len(slots))
            slots.append((sigma, codes))
            outs.append((sigma, *(fam.CODE_SIGN[c] for c in codes)))
        s1, p = (1.0, params[0]) if name == "empty" else params
        firsts = [first[i] for i in range(len(first))]
        groups[name].append((int(s1), int(p), *firsts, *[-1] * (4 - len(firsts))))
    rows = [row for group in groups.values() for row in group + [(0, 0, -1, -1, -1, -1)] * (4 - len(group))]
    return tuple(v for row in rows for v in row), tuple(v for out in outs for v in out), tuple(slots)


def _arrays(fams: tuple, outs: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tables as the compiled kernel takes them (1-D int64 / float64 arrays)."""
    return (np.array(fams, dtype=np.int64), np.array(outs, dtype=np.float64),
            np.array(CONSTS, dtype=np.float64))


#: True when the kernel is compiled: numba available (:mod:`._jit`) and this module's bytecode
#: not instrumented by a fuzzer (numba cannot compile that; the fuzzer explores the Python code).
JIT: bool = _jit.JIT and not _jit.instrumented(_tables)
#: Which backend runs, for reports.
BACKEND: str = "interpreted (instrumented bytecode)" if _jit.JIT and not JIT else _jit.BACKEND
njit = _jit.njit if JIT else (lambda fn: fn)

_PLAN = {key: _tables(s) for key, s in (("ccw", (1.0,)), ("cw", (-1.0,)), ("either", (1.0, -1.0)))}
#: Per direction: (sigma, codes) of each plan slot.
SLOTS = {key: plan[2] for key, plan in _PLAN.items()}
#: Per direction: the (fams, outs, consts) arguments of :func:`solve` as plain tuples (fast when
#: interpreted) ...
PY_TABLES = {key: (plan[0], plan[1], CONSTS) for key, plan in _PLAN.items()}
#: ... and as the arguments of the entries used: arrays when compiled.
TABLES = {key: _arrays(plan[0], plan[1]) for key, plan in _PLAN.items()} if JIT else PY_TABLES
#: Per direction: the codes of each plan slot, flat (M x 3,) int64 (for :func:`solve_rows`).
SLOT_CODES = {key: np.array([c for _, codes in plan[2] for c in codes], dtype=np.int64)
              for key, plan in _PLAN.items()}


@njit
def _verify(x: float, y: float, cth: float, sth: float, r: float, sigma: float, tol: float,
            htol: float) -> bool:
    """fam.verify on floats: (x, y) is on the circle (within ``tol`` m) and the heading th (given as
    cos th, sin th) is its tangent heading for ``sigma`` (within ``htol`` rad)."""
    d = _sqrt(x * x + y * y)
    ds = d if d > 0.0 else 1.0
    ex = cth + sigma * y / ds
    ey = sth - sigma * x / ds
    return (abs(d - r) <= tol) & (ex * ex + ey * ey <= htol * htol)


@njit
def _arc(rho: float, s: float, ax: float, ay: float, bx: float, by: float, lo: float, hi: float,
         two_pi: float) -> float:
    """Length (m) of the turn ``s`` from heading vector a to b: :func:`._families.arc_angle` times
    ``rho``, its angle wrapped to [0, 2*pi) and taken as 0 below ``lo`` or above ``hi`` (rad)."""
    t = _atan2(s * (ax * by - ay * bx), ax * bx + ay * by)
    if t < 0.0:
        t = t + two_pi
    return rho * (0.0 if t < lo or t > hi else t)


#: The kernel's scratch buffer: 5 numbers per candidate (at most one candidate per plan slot, 62
#: slots for "either"), then from WORK 5 numbers per CSC line.
WORK = 5 * 64
KEEP_SIZE = WORK + 5 * 4


#: Whether the kernel bounds its candidates before computing their turns with atan2: when compiled.
#: Interpreted, atan2 is cheaper than the polynomial, and the kernel computes every turn it needs.
BOUNDS: bool = JIT


@njit
def _angle(yv: float, xv: float, two_pi: float) -> float:
    """atan2(yv, xv) wrapped to [0, 2 pi) as :func:`_arc` wraps it, within :data:`ATAN_ERR` (rad), by
    a polynomial; NaN where both are 0 or either is NaN."""
    u = abs(yv)
    v = abs(xv)
    m = u if u > v else v
    if not m > 0.0:
        return math.nan
    z = (v if u > v else u) / m
    w = z * z
    c = _ATAN_POLY
    w2 = w * w  # P(w) by Estrin's scheme: shorter dependency chains than Horner's
    t = z * (((c[0] + w * c[1]) + w2 * (c[2] + w * c[3])) + (w2 * w2) * ((c[4] + w * c[5]) + w2 * c[6]))
    if u > v:
        t = 0.5 * _PI - t
    if xv < 0.0:
        t = _PI - t
    if yv < 0.0:
        t = two_pi - t
    return t


@njit
def _arc_bounds(rho: float, s: float, ax: float, ay: float, bx: float, by: float, lo: float, hi: float,
                two_pi: float) -> tuple[float, float]:
    """Bounds (lb, ub) (m) of :func:`_arc` with the same arguments, in floating point too, without
    atan2: lb is 0 where the turn may be snapped to 0; (-inf, inf) where the angle is unknown."""
    t = _angle(s * (ax * by - ay * bx), ax * bx + ay * by, two_pi)  # atan2's arguments as in _arc
    if not t == t:
        return -_INF, _INF
    ub = rho * (t + ATAN_ERR)
    if t - ATAN_ERR < lo or t + ATAN_ERR > hi:
        return 0.0, ub
    return rho * (t - ATAN_ERR), ub


@njit
def _arc_lb(rho: float, s: float, ax: float, ay: float, bx: float, by: float, lo: float, hi: float,
            two_pi: float) -> float:
    """The lower bound of :func:`_arc_bounds`."""
    return _arc_bounds(rho, s, ax, ay, bx, by, lo, hi, two_pi)[0]


@njit
def _keep(keep, nk: int, best: float, thr: float, tie: float, scale: float, L: float, slot: int, g1: float,
          g2: float, g3: float) -> tuple[int, float, float]:
    """Put a candidate within the running threshold (length ``L`` m, plan ``slot``, segment lengths
    m) in the buffer at ``nk``; (the buffer's new end, the shortest so far, its tie threshold)."""
    if L < best:
        best = L
        thr = best + tie * (best + scale)
    keep[nk] = L
    keep[nk + 1] = slot
    keep[nk + 2] = g1
    keep[nk + 3] = g2
    keep[nk + 4] = g3
    return nk + 5, best, thr


@njit
def solve(x0: float, y0: float, th0: float, cx: float, cy: float, r: float, rho: float,
          fams, outs, consts) -> tuple[int, float, float, float]:
    """(slot, seg1, seg2, seg3 (m)) of the plan's first pick if it verifies, else (DECLINED, 0, 0, 0).

    Inputs: start pose (x0, y0 m; th0 rad), circle centre (cx, cy m), radius r (m) and turn radius
    rho (m), finite, r and rho > 0; the direction's tables ``fams, outs, consts`` (:data:`TABLES`
    or :data:`PY_TABLES`)."""
    return _solve_into(x0, y0, th0, cx, cy, r, rho, fams, outs, consts, np.empty(KEEP_SIZE))


@njit
def _solve_into(x0: float, y0: float, th0: float, cx: float, cy: float, r: float, rho: float,
                fams, outs, consts, keep) -> tuple[int, float, float, float]:
    """:func:`solve`, with ``keep`` (:data:`KEEP_SIZE` floats, list or array) as the scratch
    buffer of the candidates within the running tie threshold."""
    two_pi = consts[0]
    arc_snap = consts[1]
    tie = consts[3]
    sq3 = consts[4]
    two = consts[7]
    three = consts[8]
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
    tol = consts[2] * scale + rnd
    snap = arc_snap + 2.0 * tol / rho  # fam.snap_angle
    # fam.context: the start circles (c1x, c1y, R1, power), s1 = +1 (L) and -1 (R)
    # (s1*rho*v = +-(rho*v))
    cr = 2.0 * rho * (hx * py - hy * px)
    rhy = rho * hy
    rhx = rho * hx
    lx = px - rhy
    ly = py + rhx
    rx = px + rhy
    ry = py - rhx
    RL = _sqrt(lx * lx + ly * ly)
    RR = _sqrt(rx * rx + ry * ry)
    pL = d2 + cr
    pR = d2 - cr
    # k = r - s*sigma*rho of the families (and r + s*sigma*rho of family_needed's CC test): one
    # of these two, exactly (the products with s*sigma = +-1 are exact)
    ke = r + rho
    ki = r - rho
    Ke = abs(ke)
    Ki = abs(ki)

    best = _INF  # the shortest candidate so far, and the tie threshold above it
    thr = _INF
    nk = 0  # candidates within the running threshold: keep[nk - 5:nk] = L, slot, seg1, seg2, seg3

    if abs(d - r) <= tol:  # the empty path (circle._solve_reference's on_circle test); rare
        for i in range(4):
            b = i * 6  # group 0
            if fams[b] == 0:
                break
            sg = fams[b + 1]
            # fam.empty
            de = _sqrt(px * px + py * py)
            ds = de if de > 0.0 else 1.0
            ex = hx + sg * py / ds
            ey = hy - sg * px / ds
            ok = (abs(de - r) <= tol) & (ex * ex + ey * ey <= _pow(tol / r, two)) & (de > 0.0)
            L = 0.0 if ok else _INF
            if L <= thr and L < _INF:
                nk, best, thr = _keep(keep, nk, best, thr, tie, scale, L, fams[b + 2], 0.0, 0.0, 0.0)
    # single arcs, where a start circle touches the target (family_needed's test); rare
    if abs(RL - Ki) <= tol or abs(RL - Ke) <= tol or abs(RR - Ki) <= tol or abs(RR - Ke) <= tol:
        for i in range(4):
            b = (4 + i) * 6  # group 1
            s1 = fams[b]
            if s1 == 0:
                break
            sg = fams[b + 1]
            if s1 > 0:
                c1x = lx
                c1y = ly
                R1 = RL
            else:
                c1x = rx
                c1y = ry
                R1 = RR
            if not abs(R1 - (Ki if s1 * sg > 0 else Ke)) <= tol:
                continue
            # fam.single_arc
            k = r - s1 * sg * rho
            K = abs(k)
            if not ((abs(R1 - K) <= tol) & (K > 2.0 * tol)):
                continue
            f = sg if k >= 0.0 else -sg
            ex = c1x / R1
            ey = c1y / R1
            bx = -f * ey
            by = f * ex
            L = _arc(rho, s1, hx, hy, bx, by, snap, two_pi - snap, two_pi)
            if L <= thr and L < _INF:
                nk, best, thr = _keep(keep, nk, best, thr, tie, scale, L, fams[b + 2], L, 0.0, 0.0)

    # CSC. fam.csc_ends: per end (tau, bsg) = (-1, -1), (-1, +1), (+1, -1), (+1, +1) the tangent
    # point b = bsg*m, whether it exists and the last arc arc3 (fam.csc_last, fam.csc_end). The
    # last arcs A0..A3 (rho * ge, rho * (2 pi - ge), rho * (pi + gi), rho * (pi - gi)) are
    # computed when a candidate needs them; until then bounds of them (B*lo <= A* <= B*hi).
    me = (Ke - rho) * (Ke + rho)
    me = _sqrt(me if me > 0.0 else 0.0)
    mi = (Ki - rho) * (Ki + rho)
    mi = _sqrt(mi if mi > 0.0 else 0.0)
    xe = Ke >= rho - tol
    xi = Ki >= rho - tol
    end_b = (-me, me, -mi, mi)
    bounding = BOUNDS  # (a local: cheaper to read when interpreted)
    if bounding:
        ge_a = _angle(me, rho, two_pi)
        gi_a = _angle(mi, rho, two_pi) if xi else 0.0  # (internal ends exist only if xi)
        B_lo = (rho * (ge_a - ATAN_ERR), rho * (two_pi - (ge_a + ATAN_ERR)), rho * (_PI + (gi_a - ATAN_ERR)),
                rho * (_PI - (gi_a + ATAN_ERR)))
        B_hi = (rho * (ge_a + ATAN_ERR), rho * (two_pi - (ge_a - ATAN_ERR)), rho * (_PI + (gi_a + ATAN_ERR)),
                rho * (_PI - (gi_a - ATAN_ERR)))
    else:
        B_lo = (-_INF, -_INF, -_INF, -_INF)
        B_hi = (_INF, _INF, _INF, _INF)
    A0 = A1 = A2 = A3 = 0.0
    have_e = have_i = False
    ntol = -tol
    pmin = -2.0 * rho * tol
    rho_sq = rho * rho
    csnap = arc_snap * rho + 2.0 * tol
    # fam.csc_line's |a|, a^2 + rho^2 and snap (fam.csc_snap) depend only on the start circle: the
    # same floats for both signs of a (asg = +-1), so computed once per circle
    la_L = _sqrt(pL if pL > 0.0 else 0.0)
    la_R = _sqrt(pR if pR > 0.0 else 0.0)
    R1sq_L = la_L * la_L + rho_sq
    R1sq_R = la_R * la_R + rho_sq
    cs_L = csnap / (la_L if la_L > rho else rho)
    cs_R = csnap / (la_R if la_R > rho else rho)
    # Per line, fam.csc_line's (a, u, snap), then fam.csc_finish of its four ends (external b = -m,
    # +m, then internal b = -m, +m). Compiled, in two passes: the first (no atan2) keeps each
    # line's (a, u, snap) and a lower bound of its candidates in the work part of the buffer, and
    # caps the threshold with the least upper bound of all; the second finishes the lines whose
    # bound is within the threshold. Interpreted, in one pass, without bounds.
    ub_min = _INF
    for phase in range(2):
        first_pass = phase == 0
        if first_pass and not bounding:
            continue
        stored = bounding and not first_pass
        for i in range(4):
            w = WORK + 5 * i
            b = (8 + i) * 6  # group 2
            s1 = fams[b]
            if s1 == 0:
                break
            if stored:  # the line as the first pass left it
                if not keep[w + 4] <= thr:
                    continue
                a = keep[w]
                ux = keep[w + 1]
                uy = keep[w + 2]
                cs = keep[w + 3]
            else:
                if first_pass:
                    keep[w + 4] = _INF
                asg = fams[b + 1]
                if s1 > 0:
                    c1x = lx
                    c1y = ly
                    power = pL
                    R1sq = R1sq_L
                    cs = cs_L
                else:
                    c1x = rx
                    c1y = ry
                    power = pR
                    R1sq = R1sq_R
                    cs = cs_R
                # fam.csc_line
                if not power >= pmin:
                    continue
                a = asg * (la_L if s1 > 0 else la_R)
                sr = s1 * rho
                ux = (a * c1x + sr * c1y) / R1sq
                uy = (a * c1y - sr * c1x) / R1sq
            if first_pass:
                lb1, ub1 = _arc_bounds(rho, s1, hx, hy, ux, uy, cs, two_pi - cs, two_pi)
                lb = _INF
                for k in range(4):
                    st = end_b[k] - a
                    if (xe if k < 2 else xi) and st >= ntol:
                        st = 0.0 if st <= tol else st
                        lbk = lb1 + st + B_lo[k]
                        ubk = ub1 + st + B_hi[k]
                        lb = lbk if lbk < lb else lb
                        ub_min = ubk if ubk < ub_min else ub_min
                keep[w] = a
                keep[w + 1] = ux
                keep[w + 2] = uy
                keep[w + 3] = cs
                keep[w + 4] = lb
                continue
            arc1 = _arc(rho, s1, hx, hy, ux, uy, cs, two_pi - cs, two_pi)
            if arc1 > thr:
                continue  # every candidate on this line is at least arc1 long
            for k in range(4):
                if not (xe if k < 2 else xi):
                    continue
                st = end_b[k] - a
                if st >= ntol:
                    if st <= tol:
                        st = 0.0
                    if bounding and arc1 + st + B_lo[k] > thr:
                        continue
                    if k < 2:  # the last arc, external (computed once, when first needed)
                        if not have_e:
                            ge = _atan2(me, rho)
                            A0 = rho * ge
                            A1 = rho * (two_pi - ge)
                            have_e = True
                        ak = A0 if k == 0 else A1
                    else:  # internal
                        if not have_i:
                            gi = _atan2(mi, rho)
                            A2 = rho * (_PI + gi)
                            A3 = rho * (_PI - gi)
                            have_i = True
                        ak = A2 if k == 2 else A3
                    L = arc1 + st + ak
                    if L <= thr:
                        nk, best, thr = _keep(keep, nk, best, thr, tie, scale, L, fams[b + 2 + k], arc1, st, ak)
        if first_pass and ub_min < _INF:
            # no candidate longer than the threshold of the least upper bound can be picked
            t = ub_min + tie * (ub_min + scale)
            thr = t if t < thr else thr

    # CC: family_needed's test, then fam.cc (k = r - s2*sigma*rho: ke where s1*sigma = +1)
    rho2 = 2.0 * rho
    tol2 = 2.0 * tol
    tol8 = 8.0 * tol
    rr4 = rho2 * rho2
    snap_hi = two_pi - snap
    for i in range(4):
        b = (12 + i) * 6  # group 3
        s1 = fams[b]
        if s1 == 0:
            break
        sg = fams[b + 1]
        if s1 * sg > 0:
            k = ke
            K = Ke
        else:
            k = ki
            K = Ki
        if s1 > 0:
            c1x = lx
            c1y = ly
            R1 = RL
        else:
            c1x = rx
            c1y = ry
            R1 = RR
        if not (R1 <= K + rho2 + tol and R1 >= abs(K - rho2) - tol):
            continue
        KR = K + R1
        ysq4 = (rho2 - K + R1) * (rho2 + K - R1) * (KR - rho2) * (KR + rho2)
        R1s = R1 if R1 > 0.0 else 1.0
        # (ysq4 >= 0 passes the last test whatever pow gives: its right side is <= 0)
        if not (K > tol2 and R1 > tol and (ysq4 >= 0.0 or ysq4 >= -(tol8 * _pow(KR + rho2, three)))):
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
        for j in range(2):
            # c2 = (x*ex - sgn*y*ey, x*ey + sgn*y*ex) for sgn = +1, -1 (sgn*y*v = +-(y*v) exactly)
            if j == 0:
                c2x = xex - yey
                c2y = xey + yex
            else:
                c2x = xex + yey
                c2y = xey - yex
            tx = -s1 * (c2y - c1y)
            ty = s1 * (c2x - c1x)
            bx = -f * c2y
            by = f * c2x
            if bounding and thr < _INF:  # lower bounds first (no atan2)
                lb1 = _arc_lb(rho, s1, hx, hy, tx, ty, snap, snap_hi, two_pi)
                if lb1 > thr or lb1 + _arc_lb(rho, s2, tx, ty, bx, by, snap, snap_hi, two_pi) > thr:
                    continue
            a1 = _arc(rho, s1, hx, hy, tx, ty, snap, snap_hi, two_pi)
            if a1 > thr:
                continue
            a2 = _arc(rho, s2, tx, ty, bx, by, snap, snap_hi, two_pi)
            L = a1 + a2
            if L <= thr:
                nk, best, thr = _keep(keep, nk, best, thr, tie, scale, L, fams[b + 2 + j], a1, a2, 0.0)

    # CCC, only if no candidate so far is <= pi*rho (fam.ccc_floor; decided once, as the plan
    # does); fam.ccc's scalar branch (k = r - s1*sigma*rho: ki where s1*sigma = +1)
    if best > _PI * rho:
        sq3m = 2.0 - sq3
        sq3p = 2.0 + sq3
        p2 = 16.0 * rho * rho
        q4 = 0.25 * p2
        slack = consts[9] * rho_sq
        ph_lo = consts[10]
        r4 = 4.0 * rho + tol
        for i in range(4):
            b = (16 + i) * 6  # group 4
            s1 = fams[b]
            if s1 == 0:
                break
            sg = fams[b + 1]
            if s1 * sg > 0:
                k = ki
                K = Ki
            else:
                k = ke
                K = Ke
            if s1 > 0:
                c1x = lx
                c1y = ly
                R1 = RL
            else:
                c1x = rx
                c1y = ry
                R1 = RR
            dm = R1 - K
            if not (abs(dm) <= r4 and K > tol2 and R1 > tol):  # (also family_needed's test)
                continue
            dp = R1 + K
            dpr = dp + rho
            delta = (sq3m * R1 * R1 + sq3p * K * K - q4) * (sq3p * R1 * R1 + sq3m * K * K - q4)
            if not (delta >= 0.0 or delta >= -tol * _pow(dp + rho2, two) * dpr):  # (as for CC)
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
            if va <= vb:
                vlo = va
                vhi = vb
            else:
                vlo = vb
                vhi = va
            if wa <= wb:
                wlo = wa
                whi = wb
            else:
                wlo = wb
                whi = wa
            for root in range(2):  # (vlo, whi), then (vhi, wlo)
                v = vlo if root == 0 else vhi
                w = whi if root == 0 else wlo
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
                dd = _sqrt(u)
                if bounding and thr < two_pi * rho and K + R1 <= ROOT_GUARD * rho:
                    # The root's candidates turn phi or 2 pi - phi on the middle circle, phi the
                    # angle at c2 of the triangle c1 c2 c3 (tan(phi / 2) = dd / (2 hd)). Away from 0
                    # and pi the phi one is dropped (REFLEX_SLACK), and 2 pi - phi alone may already
                    # exceed the threshold: then no candidate of this root can be kept.
                    ph = 2.0 * _angle(0.5 * dd, hd, two_pi)
                    if ph > ph_lo and ph < _PI - ph_lo and rho * (two_pi - (ph + PHI_ERR)) > thr:
                        continue
                # fam._ccc_arcs
                cchi = (w - v) / s4
                schi = 2.0 * _sqrt(v * w) / s4
                cex = cchi * ex
                sey = schi * ey
                cey = cchi * ey
                sex = schi * ex
                for j in range(2):
                    # c3 = K * (cchi*ex - sgn*schi*ey, cchi*ey + sgn*schi*ex), sgn = +1, -1
                    if j == 0:
                        c3x = K * (cex - sey)
                        c3y = K * (cey + sex)
                        sgn = 1.0
                    else:
                        c3x = K * (cex + sey)
                        c3y = K * (cey - sex)
                        sgn = -1.0
                    c2x = 0.5 * (c1x + c3x) - sgn * (c3y - c1y) * hd / dd
                    c2y = 0.5 * (c1y + c3y) + sgn * (c3x - c1x) * hd / dd
                    ax = -s1 * (c2y - c1y)
                    ay = s1 * (c2x - c1x)
                    bx = -s2 * (c3y - c2y)
                    by = s2 * (c3x - c2x)
                    if s2 * (ax * by - ay * bx) > slack:  # a middle turn clearly below pi
                        continue
                    if bounding and thr < _INF:  # lower bounds first (no atan2)
                        lb1 = _arc_lb(rho, s1, hx, hy, ax, ay, snap, snap_hi, two_pi)
                        if lb1 > thr:
                            continue
                        lb12 = lb1 + _arc_lb(rho, s2, ax, ay, bx, by, snap, snap_hi, two_pi)
                        if lb12 > thr or lb12 + _arc_lb(rho, s1, bx, by, -f * c3y, f * c3x, snap, snap_hi,
                                                        two_pi) > thr:
                            continue
                    a1 = _arc(rho, s1, hx, hy, ax, ay, snap, snap_hi, two_pi)
                    if a1 > thr:
                        continue
                    a2 = _arc(rho, s2, ax, ay, bx, by, snap, snap_hi, two_pi)
                    a12 = a1 + a2
                    if a12 > thr:
                        continue
                    gx = -f * c3y
                    gy = f * c3x
                    a3 = _arc(rho, s1, bx, by, gx, gy, snap, snap_hi, two_pi)
                    L = a12 + a3
                    if L <= thr:
                        nk, best, thr = _keep(keep, nk, best, thr, tie, scale, L, fams[b + 2 + 2 * root + j], a1, a2,
                                              a3)

    # The first pick: the earliest slot within the tie threshold of the shortest.
    thr = best + tie * (best + scale)
    pick = -1
    first = _INF  # (slots are stored as floats, exactly)
    for n in range(0, nk, 5):
        L = keep[n]
        if L <= thr and L < _INF and keep[n + 1] < first:
            pick = n
            first = keep[n + 1]
    if pick < 0:
        return DECLINED, 0.0, 0.0, 0.0
    L = keep[pick]
    slot = int(first)
    g1 = keep[pick + 2]
    g2 = keep[pick + 3]
    g3 = keep[pick + 4]
    o = 4 * slot  # outs[o]: sigma, outs[o + 1 + n]: turn sign of segment n
    # fam.integrate
    x = px
    y = py
    th = th0
    c0 = hx
    s0 = hy
    for n in range(3):
        s = outs[o + 1 + n]
        ln = g1 if n == 0 else (g2 if n == 1 else g3)
        if s == 0:
            x = x + ln * c0
            y = y + ln * s0
            th = th + s * ln / rho
        else:
            th = th + s * ln / rho
            cn = _cos(th)
            sn = _sin(th)
            x = x + s * rho * (sn - s0)
            y = y - s * rho * (cn - c0)
            c0 = cn
            s0 = sn
    # fam.tolerances' verification tolerances, at relax = 1 (VERIFY_RELAX[0])
    vtol = consts[5] * (r if r > rho else rho) + consts[6] * d + 10.0 * rnd
    htol = 2.0 * snap + 2.0 * tol / r
    # (c0, s0 are cos th, sin th: those of the last turn, which straights do not change, or of th0;
    # the sign of a zero sine may differ, which the squares in the test do not see)
    if _verify(x, y, c0, s0, r, outs[o], vtol, htol + 2.0 * snap / r * L):
        return slot, g1, g2, g3
    return DECLINED, 0.0, 0.0, 0.0


#: The compiled kernel matches the interpreted one bit for bit and, like it, raises nothing, for
#: problems within these bounds (no product or ``pow`` overflows, no divisor underflows to 0):
#: radii >= _TINY m, |x0| + |y0| + |cx| + |cy| + r + rho <= _HUGE m. Outside (never in practice),
#: the compiled entries return OUT_OF_RANGE and the callers run the interpreted kernel / numpy.
_TINY = 1e-60
_HUGE = 1e60


@njit
def _in_range(x0: float, y0: float, cx: float, cy: float, r: float, rho: float) -> bool:
    """True if the problem is within the bounds above."""
    return r >= _TINY and rho >= _TINY and abs(x0) + abs(y0) + abs(cx) + abs(cy) + r + rho <= _HUGE


@njit
def _checked(x0: float, y0: float, th0: float, cx: float, cy: float, r: float, rho: float,
             fams, outs, consts) -> tuple[int, float, float, float]:
    """:func:`solve` within :func:`_in_range`, else (OUT_OF_RANGE, 0, 0, 0)."""
    if not _in_range(x0, y0, cx, cy, r, rho):
        return OUT_OF_RANGE, 0.0, 0.0, 0.0
    return solve(x0, y0, th0, cx, cy, r, rho, fams, outs, consts)


@njit
def solve_rows(x0, y0, th0, cx, cy, r, rho, fams, outs, consts, slot_codes, slot, seg, codes, sigma) -> None:
    """The batch's row loop (compiled): per row i of the (n,) float arrays (as for :func:`solve`),
    ``slot[i]`` ((n,) int64: plan slot, DECLINED or OUT_OF_RANGE); for a picked slot also its
    segment lengths ``seg[i]`` ((n, 3) m) and codes ``codes[i]`` ((n, 3) int64, 1 L, 2 R, 3 S),
    zero-length pieces dropped (flight order kept, zero-padded), and ``sigma[i]`` (+1 ccw, -1 cw).
    Tables as for :func:`solve`, and ``slot_codes``, the codes of each slot (:data:`SLOT_CODES`)."""
    keep = np.empty(KEEP_SIZE)
    for i in range(x0.shape[0]):
        if _in_range(x0[i], y0[i], cx[i], cy[i], r[i], rho[i]):
            s, g1, g2, g3 = _solve_into(x0[i], y0[i], th0[i], cx[i], cy[i], r[i], rho[i], fams, outs, consts,
                                        keep)
        else:
            s, g1, g2, g3 = OUT_OF_RANGE, 0.0, 0.0, 0.0
        slot[i] = s
        for q in range(3):
            seg[i, q] = 0.0
            codes[i, q] = 0
        if s < 0:
            continue
        sigma[i] = outs[4 * s]
        j = 0
        for q in range(3):
            c = slot_codes[3 * s + q]
            g = g1 if q == 0 else (g2 if q == 1 else g3)
            if c > 0 and g > 0.0:
                seg[i, j] = g
                codes[i, j] = c
                j += 1


_solve_into_py = getattr(_solve_into, "py_func", _solve_into)


def interpreted(x0: float, y0: float, th0: float, cx: float, cy: float, r: float, rho: float,
                fams, outs, consts) -> tuple[int, float, float, float]:
    """:func:`solve`, interpreted: the kernel's own code. Where numba is available its small
    helpers are compiled, so the buffer is an array (a compiled helper takes no list); else it is
    a list, which is faster interpreted."""
    keep = np.empty(KEEP_SIZE) if JIT else [0.0] * KEEP_SIZE
    slot, g1, g2, g3 = _solve_into_py(x0, y0, th0, cx, cy, r, rho, fams, outs, consts, keep)
    return slot, float(g1), float(g2), float(g3)


#: The kernel entry :func:`first_pick` calls (with the direction's :data:`TABLES`).
_entry = _checked if JIT else interpreted


def first_pick(x0: float, y0: float, th0: float, cx: float, cy: float, r: float, rho: float,
               direction: str) -> Optional[Result]:
    """(sigma, codes, segment lengths (m)) of the plan's first pick if it verifies, else None (the
    caller then runs the full walk). Inputs as for :func:`solve` (floats), ``direction`` "cw",
    "ccw" or "either"; the compiled kernel where it applies, else the interpreted one."""
    slot, g1, g2, g3 = _entry(x0, y0, th0, cx, cy, r, rho, *TABLES[direction])
    if slot == OUT_OF_RANGE:
        slot, g1, g2, g3 = interpreted(x0, y0, th0, cx, cy, r, rho, *PY_TABLES[direction])
    if slot < 0:
        return None
    sigma, codes = SLOTS[direction][slot]
    return sigma, codes, (g1, g2, g3)
