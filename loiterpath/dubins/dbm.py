"""The discretisation-based method DBM(l): the paper's baseline for the shortest path to a circle.

Frame: local, x east, y north, metres; heading in radians from +x, counter-clockwise.

DBM(l) samples the arrival point on the target circle at the angles ``2*pi*i/l`` (the paper lists
``i = 0..l``; ``i = l`` is the same point as ``i = 0`` and is not evaluated twice), takes the
shortest configuration-to-configuration Dubins path to each arrival pose (point, tangent heading
of the requested circulation: ``angle + pi/2`` for "ccw", ``angle - pi/2`` for "cw") and keeps the
best. It is approximate (it misses isolated optima) and costs ``l`` Dubins solutions per problem.

The batch version is vectorised over arrival angles and problems at once, in chunks that bound the
memory, on the same six-word kernel as :func:`loiterpath.dubins.c2c.c2c_lengths`: the goal's turn
circle centres are ``c + (r +- rho) * (cos a, sin a)``, so the centre differences the kernel needs
come from one table of (cos a, sin a) shared by all problems.
"""

from __future__ import annotations

import math

import numpy as np

from . import _inputs
from .c2c import _DOMAIN, _EPS, _SNAP, TWO_PI, _mod_v, shortest_path
from .path import DubinsPath

__all__ = ["dbm_path_to_circle", "dbm_lengths_to_circle"]

_HALF_PI = 0.5 * math.pi
# Elements (problems x arrival poses) evaluated per chunk: large enough to amortise numpy's
# per-call overhead, small enough that the ~20 temporaries stay in cache.
_CHUNK = 1 << 14


def _levels(levels) -> int:
    try:
        ok = int(levels) == levels and int(levels) >= 1
    except (TypeError, ValueError):
        ok = False
    if not ok or isinstance(levels, bool):
        raise ValueError(f"levels must be an integer >= 1, got {levels!r}")
    return int(levels)


def _table(levels: int, direction: str):
    """Arrival-angle table: cos, sin, goal heading and sigma (+1 cw, -1 ccw), each (1, M)."""
    a = TWO_PI * np.arange(levels) / levels
    sig = {"cw": [1.0], "ccw": [-1.0], "either": [1.0, -1.0]}[direction]
    ang = np.concatenate([a for _ in sig])
    sigma = np.repeat(np.asarray(sig), levels)
    th1 = ang - sigma * _HALF_PI
    return np.cos(ang)[None, :], np.sin(ang)[None, :], th1[None, :], sigma[None, :]


def _min_lengths(ex, ey, rr, th0, ux, uy, th1, sigma, snap, dom):
    """Shortest six-word length (units of rho) to each arrival pose: (n, M).

    ``ex, ey`` = (centre - start) / rho, ``rr`` = r / rho, ``th0``: (n, 1); the table: (1, M).
    The goal's left/right turn-circle centres sit at ``e + (rr + sigma) u`` / ``e + (rr - sigma) u``.
    ``snap``/``dom`` (n, 1): the kernel's tolerances (see :mod:`loiterpath.dubins.c2c`).
    """
    c0, s0 = np.cos(th0), np.sin(th0)
    kl = rr + sigma  # (n, M)
    kr = rr - sigma
    axl, ayl = ex + s0, ey - c0  # goal-centre offsets seen from the start's left centre
    axr, ayr = ex - s0, ey + c0  # ... from the start's right centre
    best = None

    # LSL and LRL share vll; RSR and RLR share vrr.
    for ax, ay, k, same_l in ((axl, ayl, kl, True), (axr, ayr, kr, False)):
        vx = k * ux
        vx += ax
        vy = k * uy
        vy += ay
        d = np.hypot(vx, vy)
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
        p = np.arcsin(h, out=h)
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
    for ax, ay, k, left in ((axl, ayl, kr, True), (axr, ayr, kl, False)):
        vx = k * ux
        vx += ax
        vy = k * uy
        vy += ay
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


def _prepare(starts, centers, radii, turn_radii):
    s_arr = np.asarray(starts, dtype=float)
    if s_arr.ndim == 1:
        s_arr = s_arr[None, :]
    n = s_arr.shape[0] if s_arr.ndim == 2 else None
    s = _inputs.batch("starts", s_arr, 3, n)
    n = s.shape[0]
    c = _inputs.batch("centers", centers, 2, n)
    r = _inputs.batch("radii", radii, None, n)
    rho = _inputs.batch("turn_radii", turn_radii, None, n)
    if np.any(r <= 0.0):
        raise ValueError("radii must be > 0")
    if np.any(rho <= 0.0):
        raise ValueError("turn_radii must be > 0")
    return s, c, r, rho


def _dbm_table(s, c, r, rho, levels: int, direction: str, want_arg: bool):
    """Best lengths (metres, (N,)) and, with ``want_arg``, the best table column per problem."""
    ux, uy, th1, sigma = _table(levels, direction)
    m = ux.shape[1]
    n = s.shape[0]
    ex = ((c[:, 0] - s[:, 0]) / rho)[:, None]
    ey = ((c[:, 1] - s[:, 1]) / rho)[:, None]
    rr = (r / rho)[:, None]
    th0 = s[:, 2:3]
    mag = (np.maximum(np.abs(s[:, :2]).max(axis=1), np.abs(c).max(axis=1) + r) / rho)[:, None]
    snap = np.maximum(_SNAP, 16.0 * _EPS * mag)
    dom = np.maximum(_DOMAIN, 16.0 * _EPS * mag)
    out = np.empty(n)
    arg = np.empty(n, dtype=np.int64) if want_arg else None
    rows = max(1, _CHUNK // m)
    for i in range(0, n, rows):
        j = min(n, i + rows)
        lens = _min_lengths(ex[i:j], ey[i:j], rr[i:j], th0[i:j], ux, uy, th1, sigma, snap[i:j], dom[i:j])
        if want_arg:
            k = np.argmin(lens, axis=1)
            arg[i:j] = k
            out[i:j] = lens[np.arange(j - i), k]
        else:
            out[i:j] = lens.min(axis=1)
    out *= rho
    return out, arg


def dbm_lengths_to_circle(starts, centers, radii, turn_radii, levels: int = 360, direction: str = "either") -> np.ndarray:
    """DBM(``levels``) lengths (metres, shape (N,)) for N problems.

    ``starts``: (N, 3) poses x, y (m), theta (rad) (a single (3,) pose means N = 1);
    ``centers``: (N, 2) or (2,) metres; ``radii``, ``turn_radii``: (N,) or scalars, metres > 0;
    ``direction``: "cw", "ccw" or "either" (the better of both). Raises ValueError naming the
    argument on bad input.
    """
    direction = _inputs.direction(direction)
    levels = _levels(levels)
    s, c, r, rho = _prepare(starts, centers, radii, turn_radii)
    return _dbm_table(s, c, r, rho, levels, direction, want_arg=False)[0]


def dbm_path_to_circle(start, center, radius, turn_radius, levels: int = 360, direction: str = "either") -> DubinsPath:
    """The DBM(``levels``) path: the shortest config-to-config path to the best sampled arrival pose.

    ``start``: (x, y, theta) in metres and radians; ``center`` (x, y) metres; ``radius`` and
    ``turn_radius`` metres > 0; ``direction`` "cw", "ccw" or "either". The returned path's
    ``direction`` is the circulation it arrives in. Ties go to the lowest arrival angle, "cw"
    before "ccw".
    """
    start = _inputs.pose("start", start)
    center = _inputs.point("center", center)
    r = _inputs.positive("radius", radius)
    rho = _inputs.positive("turn_radius", turn_radius)
    direction = _inputs.direction(direction)
    levels = _levels(levels)
    s = np.asarray([start])
    c = np.asarray([center])
    _, arg = _dbm_table(s, c, np.asarray([r]), np.asarray([rho]), levels, direction, want_arg=True)
    k = int(arg[0])
    dirs = {"cw": ("cw",), "ccw": ("ccw",), "either": ("cw", "ccw")}[direction]
    circ = dirs[k // levels]
    a = TWO_PI * (k % levels) / levels
    heading = a + _HALF_PI if circ == "ccw" else a - _HALF_PI
    goal = (center[0] + r * math.cos(a), center[1] + r * math.sin(a), heading)
    path = shortest_path(start, goal, rho)
    return DubinsPath(start=path.start, segments=path.segments, turn_radius=rho, direction=circ)
