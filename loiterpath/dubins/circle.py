"""Exact shortest Dubins path from a pose to a circle, arriving tangent to it (scalar solver).

After Z. Chen, "On Dubins paths to a circle", Automatica 117 (2020): the optimum is one of
RLR, LRL, RSR, RSL, LSR, LSL, SR, SL, RL, LR, R, L (or empty). Every family's candidate arrival
configurations are generated in closed form (:mod:`._families`), each candidate is verified by
integrating its segments, and the shortest is kept. Constant time, no search over arrival angles.
The candidates are evaluated by :func:`._scalar.first_pick` (pruned, bit-identical to the full walk
:func:`_solve_reference`, which it falls back to if its pick does not verify; compiled with numba
when installed, see :mod:`._jit`).

Frame: local, x east, y north, metres; heading theta radians from +x, counter-clockwise.
"""

from __future__ import annotations

import math

import numpy as np

from . import _families as fam
from . import _inputs, _scalar
from .path import DubinsPath, Segment

_SIGMAS = {"ccw": (1.0,), "cw": (-1.0,), "either": (1.0, -1.0)}
_DIRECTION = {1.0: "ccw", -1.0: "cw"}
_PLANS = {key: fam.plan(s) for key, s in _SIGMAS.items()}
_NUMBER = frozenset((float, int, np.float64, np.float32))


def _fast_floats(start, center, radius, turn_radius) -> tuple[float, ...] | None:
    """The seven numbers when the inputs are plain, valid Python numbers/sequences, else None (the
    caller then validates with :mod:`._inputs`, which names the bad argument)."""
    if isinstance(start, np.ndarray):
        start = start.tolist()
    if isinstance(center, np.ndarray):
        center = center.tolist()
    if not (isinstance(start, (tuple, list)) and len(start) == 3 and isinstance(center, (tuple, list))
            and len(center) == 2):
        return None
    x0, y0, th0 = start
    cx, cy = center
    vals = (x0, y0, th0, cx, cy, radius, turn_radius)
    if not (type(x0) is float and type(y0) is float and type(th0) is float and type(cx) is float
            and type(cy) is float and type(radius) is float and type(turn_radius) is float):
        for v in vals:  # numbers (numpy floats included), as floats
            if type(v) not in _NUMBER and not isinstance(v, np.floating):
                return None
        vals = tuple(map(float, vals))
        x0, y0, th0, cx, cy, radius, turn_radius = vals
    # a finite sum means all are finite (an inf or nan anywhere makes it inf or nan; a sum that
    # overflows only sends the caller the slow way)
    if not (math.isfinite(x0 + y0 + th0 + cx + cy + radius + turn_radius) and radius > 0.0
            and turn_radius > 0.0):
        return None
    return vals


def _steps(plan) -> tuple:
    """The plan as the scalar solver walks it: per family (name, s1, sigma or asg, product
    s1*sigma, ((candidate index, ((codes, sigma), ...)), ...)); outputs grouped per candidate,
    in plan order (a CSC candidate serves both circulations)."""
    steps = []
    for name, params, outputs in plan:
        groups: list = []
        for i, codes, sigma in outputs:
            if groups and groups[-1][0] == i:
                groups[-1][1].append((codes, sigma))
            else:
                groups.append((i, [(codes, sigma)]))
        p0 = params[0]
        p1 = params[1] if len(params) > 1 else 0.0
        steps.append((name, p0, p1, p0 * p1, tuple((i, tuple(o)) for i, o in groups)))
    return tuple(steps)


_STEPS = {key: _steps(plan) for key, plan in _PLANS.items()}
_OPS = fam.SCALAR
_INF = fam.INF
_NEW = object.__new__
_KINDS = fam.CODE_KIND
_fast_solve = _scalar.first_pick


def _solve_reference(x0: float, y0: float, th0: float, cx: float, cy: float, r: float, rho: float,
                     direction: str) -> tuple[float, tuple[int, int, int], tuple[float, float, float]]:
    """(sigma, codes, segment lengths) of the shortest verified candidate (floats), by the full
    walk of the plan, without pruning: the fallback of :func:`._scalar.first_pick` (the fast path used
    by :func:`shortest_path_to_circle`) and the reference it is tested against.

    The same families, formulas (:mod:`._families`), candidate order and selection as the batch
    solver, walked with plain floats: families whose necessary condition fails are skipped, CSC
    partial results are shared between its four evaluations."""
    ops = _OPS
    px = x0 - cx
    py = y0 - cy
    hx = math.cos(th0)
    hy = math.sin(th0)
    scale, tol, vtol, htol, hslope = fam.tolerances(ops, x0, y0, cx, cy, px, py, r, rho)
    ctx = fam.context(ops, px, py, hx, hy, r, rho, tol)
    c1 = {1.0: ctx[("c1", 1.0)], -1.0: ctx[("c1", -1.0)]}
    power = {1.0: ctx[("power", 1.0)], -1.0: ctx[("power", -1.0)]}
    ends = None
    cands = []
    append = cands.append
    best = _INF
    ccc_wanted = None  # decided once, before the first CCC family (as the batch solver does)
    on_circle = abs(math.sqrt(px * px + py * py) - r) <= tol
    rho2 = 2.0 * rho
    for name, s1, p1, prod, groups in _STEPS[direction]:
        if name == "csc":
            c1x, c1y, _ = c1[s1]
            ok, a, arc1 = fam.csc_line(ops, c1x, c1y, power[s1], hx, hy, rho, s1, p1, tol)
            if not ok:
                continue
            if ends is None:
                ends = fam.csc_ends(ops, r, rho, tol)
            finish = fam.csc_finish
            found = (finish(ops, ok, a, arc1, ends[0], tol), finish(ops, ok, a, arc1, ends[1], tol),
                     finish(ops, ok, a, arc1, ends[2], tol), finish(ops, ok, a, arc1, ends[3], tol))
        elif name == "empty":
            if not on_circle:
                continue
            found = fam.empty(ops, px, py, hx, hy, r, s1, tol)
        else:
            c1x, c1y, R1 = c1[s1]
            # the necessary conditions of fam.family_needed, inline
            if name == "cc":
                K = abs(r + prod * rho)
                if not (R1 <= K + rho2 + tol and R1 >= abs(K - rho2) - tol):
                    continue
                found = fam.cc(ops, c1x, c1y, R1, hx, hy, r, rho, s1, p1, tol)
            elif name == "ccc":
                if ccc_wanted is None:
                    ccc_wanted = best > fam.ccc_floor(rho)
                if not ccc_wanted or not abs(R1 - abs(r - prod * rho)) <= 4.0 * rho + tol:
                    continue
                found = fam.ccc(ops, c1x, c1y, R1, hx, hy, r, rho, s1, p1, tol)
            else:  # arc
                if not abs(R1 - abs(r - prod * rho)) <= tol:
                    continue
                found = fam.single_arc(ops, c1x, c1y, R1, hx, hy, r, rho, s1, p1, tol)
        for i, outs in groups:
            cand = found[i]
            L = cand[0]
            if L < _INF:
                for codes, sigma in outs:
                    append((L, cand, sigma, codes))
                if L < best:
                    best = L
    for relax in fam.VERIFY_RELAX:  # a relaxed second pass only if nothing verifies (never seen)
        left = list(cands)
        lmin = best
        while left:
            thr = lmin + fam.TIE_REL * (lmin + scale)
            i = next(j for j, c in enumerate(left) if c[0] <= thr)
            L, cand, sigma, codes = left[i]
            segs = cand[1:]
            kinds = tuple(fam.CODE_SIGN[c] for c in codes)
            x, y, th = fam.integrate(ops, px, py, th0, rho, kinds, segs)
            if fam.verify(ops, x, y, th, r, sigma, relax * vtol, relax * (htol + hslope * L)):
                return sigma, codes, segs
            del left[i]
            if left:
                lmin = min(c[0] for c in left)
    raise fam.unverified(scale / min(r, rho))


def shortest_path_to_circle(start, center, radius, turn_radius, direction: str = "either") -> DubinsPath:
    """Shortest path from ``start`` (x, y, theta) to the circle (``center`` (x, y), ``radius`` m)
    flown at ``turn_radius`` m, arriving tangent to it circulating ``direction`` ("cw", "ccw" or
    "either": the shorter of the two). The result's ``direction`` is the circulation reached.

    Raises ValueError (naming the argument) on bad input.
    """
    vals = _fast_floats(start, center, radius, turn_radius)
    if vals is None or not (isinstance(direction, str) and direction in _SIGMAS):
        x0, y0, th0 = _inputs.pose("start", start)
        cx, cy = _inputs.point("center", center)
        r = _inputs.positive("radius", radius)
        rho = _inputs.positive("turn_radius", turn_radius)
        direction = _inputs.direction(direction)
    else:
        x0, y0, th0, cx, cy, r, rho = vals
    found = _fast_solve(x0, y0, th0, cx, cy, r, rho, direction)
    if found is None:  # the first pick did not verify (never seen): the full walk
        found = _solve_reference(x0, y0, th0, cx, cy, r, rho, direction)
    sigma, codes, segs = found
    segments = []
    for c, ln in zip(codes, segs):
        if c and ln > 0.0:  # Segment(kind, ln), without re-validating it
            seg = _NEW(Segment)
            attrs = seg.__dict__
            attrs["kind"] = _KINDS[c]
            attrs["length"] = ln
            segments.append(seg)
    # DubinsPath(start, segments, rho, direction) without repeating the checks (the inputs are
    # validated finite floats, the segments of positive finite length); its junction poses are
    # integrated on first use, as for any DubinsPath
    path = _NEW(DubinsPath)
    attrs = path.__dict__
    attrs["start"] = (x0, y0, th0)
    attrs["segments"] = tuple(segments)
    attrs["turn_radius"] = rho
    attrs["direction"] = _DIRECTION[sigma]
    return path
