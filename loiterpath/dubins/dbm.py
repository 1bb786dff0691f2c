"""The discretisation-based method DBM(l): the paper's baseline for the shortest path to a circle.

Frame: local, x east, y north, metres; heading in radians from +x, counter-clockwise.

DBM(l) samples the arrival point on the target circle at the angles ``2*pi*i/l`` (the paper lists
``i = 0..l``; ``i = l`` is the same point as ``i = 0`` and is not evaluated twice), takes the
shortest configuration-to-configuration Dubins path to each arrival pose (point, tangent heading
of the requested circulation: ``angle + pi/2`` for "ccw", ``angle - pi/2`` for "cw") and keeps the
best. It is approximate (it misses isolated optima) and costs ``l`` Dubins solutions per problem.

The batch version is vectorised over arrival angles and problems at once, in chunks that bound the
memory (about 16k problem x angle pairs, sized for cache), on the config-to-config kernel of
:mod:`loiterpath.dubins.c2c` (the same six-word formulas as
:func:`~loiterpath.dubins.c2c.c2c_lengths`, in the form that keeps only the running minimum). The
goal's turn-circle centres are ``c + (r +- rho) * (cos a, sin a)``, so the centre differences the
kernel needs come from one table of (cos a, sin a) shared by all problems: no trigonometry per
arrival pose beyond the kernel's own.
"""

from __future__ import annotations

import math

import numpy as np

from . import _inputs
from .c2c import _DOMAIN, _EPS, _SNAP, TWO_PI, _min_words, shortest_path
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
    glx, gly = kl * ux, kl * uy  # goal's left centre minus the circle centre
    grx, gry = kr * ux, kr * uy
    axl, ayl = ex + s0, ey - c0  # circle centre seen from the start's left turn centre
    axr, ayr = ex - s0, ey + c0  # ... from the start's right turn centre
    glx_l = glx + axl
    gly_l = gly + ayl
    grx_r = grx + axr
    gry_r = gry + ayr
    grx += axl  # goal right - start left
    gry += ayl
    glx += axr  # goal left - start right
    gly += ayr
    return _min_words((glx_l, gly_l), (grx_r, gry_r), (grx, gry), (glx, gly), th0, th1, snap, dom)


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
