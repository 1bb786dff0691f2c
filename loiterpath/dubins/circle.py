"""Exact shortest Dubins path from a pose to a circle, arriving tangent to it (scalar solver).

After Z. Chen, "On Dubins paths to a circle", Automatica 117 (2020): the optimum is one of
RLR, LRL, RSR, RSL, LSR, LSL, SR, SL, RL, LR, R, L (or empty). Every family's candidate arrival
configurations are generated in closed form (:mod:`._families`), each candidate is verified by
integrating its segments, and the shortest is kept. Constant time, no search over arrival angles.

Frame: local, x east, y north, metres; heading theta radians from +x, counter-clockwise.
"""

from __future__ import annotations

import math

from . import _families as fam
from . import _inputs
from .path import DubinsPath, Segment

_SIGMAS = {"ccw": (1.0,), "cw": (-1.0,), "either": (1.0, -1.0)}
_DIRECTION = {1.0: "ccw", -1.0: "cw"}
_PLANS = {key: fam.plan(s) for key, s in _SIGMAS.items()}


def _solve(x0, y0, th0, cx, cy, r, rho, direction):
    """(sigma, codes, segment lengths) of the shortest verified candidate (floats)."""
    px = x0 - cx
    py = y0 - cy
    hx = math.cos(th0)
    hy = math.sin(th0)
    ops = fam.SCALAR
    scale, tol, vtol = fam.tolerances(ops, x0, y0, cx, cy, px, py, r, rho)
    ctx = fam.context(ops, px, py, hx, hy, r, rho, tol)
    cands = []
    for name, params, n, codes, sigma in _PLANS[direction]:
        need = fam.family_needed(name, params, sigma, ctx[("c1", params[0])][2] if params else 0.0,
                                 r, rho, tol)
        if need is False:
            continue
        for L, a1, a2, a3 in fam.evaluate(ops, name, params, sigma, ctx):
            if L < fam.INF:
                cands.append((L, sigma, codes, (a1, a2, a3)))
    while cands:
        lmin = min(c[0] for c in cands)
        thr = lmin + fam.TIE_REL * (lmin + scale)
        i = next(j for j, c in enumerate(cands) if c[0] <= thr)
        L, sigma, codes, segs = cands[i]
        kinds = tuple(fam.CODE_SIGN[c] for c in codes)
        x, y, th = fam.integrate(ops, px, py, th0, rho, kinds, segs)
        if fam.verify(ops, x, y, th, r, sigma, vtol):
            return sigma, codes, segs
        del cands[i]
    raise RuntimeError("no candidate path verified (internal error); please report the inputs")


def shortest_path_to_circle(start, center, radius, turn_radius, direction: str = "either") -> DubinsPath:
    """Shortest path from ``start`` (x, y, theta) to the circle (``center`` (x, y), ``radius`` m)
    flown at ``turn_radius`` m, arriving tangent to it circulating ``direction`` ("cw", "ccw" or
    "either": the shorter of the two). The result's ``direction`` is the circulation reached.

    Raises ValueError (naming the argument) on bad input.
    """
    x0, y0, th0 = _inputs.pose("start", start)
    cx, cy = _inputs.point("center", center)
    r = _inputs.positive("radius", radius)
    rho = _inputs.positive("turn_radius", turn_radius)
    direction = _inputs.direction(direction)
    sigma, codes, segs = _solve(x0, y0, th0, cx, cy, r, rho, direction)
    segments = tuple(Segment(fam.CODE_KIND[c], ln) for c, ln in zip(codes, segs) if c and ln > 0.0)
    return DubinsPath(start=(x0, y0, th0), segments=segments, turn_radius=rho,
                      direction=_DIRECTION[sigma])
