"""Exact shortest Dubins path from a pose to a circle, arriving tangent to it (scalar solver).

After Z. Chen, "On Dubins paths to a circle", Automatica 117 (2020): the optimum is one of
RLR, LRL, RSR, RSL, LSR, LSL, SR, SL, RL, LR, R, L (or empty). Every family's candidate arrival
configurations are generated in closed form (:mod:`._families`), each candidate is verified by
integrating its segments, and the shortest is kept. Constant time, no search over arrival angles.

Frame: local, x east, y north, metres; heading theta radians from +x, counter-clockwise.
"""

from __future__ import annotations

import math

import numpy as np

from . import _families as fam
from . import _inputs
from .path import DubinsPath, Segment

_SIGMAS = {"ccw": (1.0,), "cw": (-1.0,), "either": (1.0, -1.0)}
_DIRECTION = {1.0: "ccw", -1.0: "cw"}
_PLANS = {key: fam.plan(s) for key, s in _SIGMAS.items()}
_NUMBER = (float, int)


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
    vals = (*start, *center, radius, turn_radius)
    for v in vals:
        if type(v) not in _NUMBER and not isinstance(v, np.floating):
            return None
    vals = tuple(float(v) for v in vals)
    for v in vals:
        if not math.isfinite(v):
            return None
    if not (vals[5] > 0.0 and vals[6] > 0.0):
        return None
    return vals


def _solve(x0: float, y0: float, th0: float, cx: float, cy: float, r: float, rho: float,
           direction: str) -> tuple[float, tuple[int, int, int], tuple[float, float, float]]:
    """(sigma, codes, segment lengths) of the shortest verified candidate (floats)."""
    px = x0 - cx
    py = y0 - cy
    hx = math.cos(th0)
    hy = math.sin(th0)
    ops = fam.SCALAR
    scale, tol, vtol, htol, hslope = fam.tolerances(ops, x0, y0, cx, cy, px, py, r, rho)
    ctx = fam.context(ops, px, py, hx, hy, r, rho, tol)
    cands = []
    best = fam.INF
    ccc_wanted = None  # decided once, before the first CCC family (as the batch solver does)
    on_circle = abs(math.sqrt(px * px + py * py) - r) <= tol
    for name, params, outputs in _PLANS[direction]:
        if name == "empty":
            if not on_circle:
                continue
        elif name != "csc":
            if name == "ccc":
                if ccc_wanted is None:
                    ccc_wanted = best > fam.ccc_floor(rho)
                if not ccc_wanted:
                    continue
            if not fam.family_needed(name, params, ctx[("c1", params[0])][2], r, rho, tol):
                continue
        found = fam.evaluate(ops, name, params, ctx)
        for i, codes, sigma in outputs:
            cand = found[i]
            L = cand[0]
            if L < fam.INF:
                cands.append((L, cand, sigma, codes))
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
    raise RuntimeError("no candidate path verified (internal error); please report the inputs")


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
    sigma, codes, segs = _solve(x0, y0, th0, cx, cy, r, rho, direction)
    segments = tuple(Segment(fam.CODE_KIND[c], ln) for c, ln in zip(codes, segs) if c and ln > 0.0)
    return DubinsPath(start=(x0, y0, th0), segments=segments, turn_radius=rho,
                      direction=_DIRECTION[sigma])
