"""Independent brute-force references for the Dubins solvers (test code, not the package's).

Nothing here imports :mod:`loiterpath`. The config-to-config solver below is built from explicit
turn-circle geometry (centres, tangent lines, the middle circle of CCC words on both sides), which
is a different construction from the package's closed-form kernel, so the two check each other.

Frame: x east, y north (metres); heading in radians from +x, counter-clockwise. "ccw" arrival on
the target circle means heading = arrival angle + pi/2, "cw" arrival angle - pi/2.

Public helpers:

* :func:`c2c_reference` - shortest of the six words between two poses, (length, word, lengths).
* :func:`integrate` - fly a list of (kind, length) segments from a pose.
* :func:`brute_force_to_circle` - shortest length to a circle: dense arrival-angle grid, golden
  section on every local minimum, plus exact geometric candidates for the isolated/boundary optima
  a grid cannot find.
"""

from __future__ import annotations

import math

TAU = 2.0 * math.pi
SNAP = 1e-13  # a sweep within SNAP below 2*pi is a rounded 0
# Tolerances stay near rounding level: close to tangent turn circles the Dubins distance is not
# Lipschitz in the goal, and a loose tolerance admits near-miss "paths" measurably shorter than
# any real one (a golden-section search finds them).
ZERO = 1e-13  # coincident turn circles (relative to rho)
DOMAIN = 1e-14  # relative slack on |C_s - C_g| <= 4 rho (none on >= 2 rho, see c2c_length)
PHI = (math.sqrt(5.0) - 1.0) / 2.0  # golden ratio conjugate

_SIDE = {"L": 1.0, "R": -1.0}


# ------------------------------------------------------------------------------------------
# config to config
# ------------------------------------------------------------------------------------------


def _sweep(h_from: float, h_to: float, side: float) -> float:
    """Angle (rad, in [0, 2pi)) turned from heading h_from to h_to, turning left (+1) or right (-1)."""
    a = math.fmod(side * (h_to - h_from), TAU)
    if a < 0.0:
        a += TAU
    if a >= TAU - SNAP:
        a = 0.0
    return a


def _centre(x: float, y: float, th: float, side: float, rho: float) -> tuple[float, float]:
    """Centre of the turn circle on ``side`` (+1 left, -1 right) of the pose."""
    return (x - side * rho * math.sin(th), y + side * rho * math.cos(th))


def _heading_on(cx: float, cy: float, px: float, py: float, side: float) -> float:
    """Heading of a vehicle at (px, py) circling (cx, cy) on ``side``."""
    wx, wy = px - cx, py - cy
    return math.atan2(side * wx, -side * wy)


def _candidates(start, goal, rho: float):
    """Every constructible six-word path as (word, [angle_or_length, ...]) in metres."""
    x0, y0, t0 = start
    x1, y1, t1 = goal
    out = []
    # CSC: tangent segment between the start circle and the goal circle.
    for a in "LR":
        sa = _SIDE[a]
        cs = _centre(x0, y0, t0, sa, rho)
        for b in "LR":
            sb = _SIDE[b]
            cg = _centre(x1, y1, t1, sb, rho)
            vx, vy = cg[0] - cs[0], cg[1] - cs[1]
            dist = math.hypot(vx, vy)
            if a == b:
                if dist < ZERO * rho:
                    out.append((a + "S" + b, [rho * _sweep(t0, t1, sa), 0.0, 0.0]))
                    continue
                psi = math.atan2(vy, vx)
                straight = dist
            else:
                if dist < 2.0 * rho:  # no slack: a clipped straight would not reach the goal
                    continue
                straight = math.sqrt(max(dist * dist - 4.0 * rho * rho, 0.0))
                psi = math.atan2(vy, vx) + sa * math.atan2(2.0 * rho, straight)  # not asin: ill-conditioned at 1
            out.append((a + "S" + b, [rho * _sweep(t0, psi, sa), straight, rho * _sweep(psi, t1, sb)]))
    # CCC: a middle circle touching both end circles, on either side of their centre line.
    for a in "LR":
        sa = _SIDE[a]
        mid = "R" if a == "L" else "L"
        cs = _centre(x0, y0, t0, sa, rho)
        cg = _centre(x1, y1, t1, sa, rho)
        vx, vy = cg[0] - cs[0], cg[1] - cs[1]
        dist = math.hypot(vx, vy)
        if dist < ZERO * rho or dist > 4.0 * rho * (1.0 + DOMAIN):
            continue
        h = math.sqrt(max(4.0 * rho * rho - 0.25 * dist * dist, 0.0))
        ux, uy = vx / dist, vy / dist
        for e in (1.0, -1.0):
            mx = 0.5 * (cs[0] + cg[0]) - e * h * uy
            my = 0.5 * (cs[1] + cg[1]) + e * h * ux
            j1 = (0.5 * (cs[0] + mx), 0.5 * (cs[1] + my))
            j2 = (0.5 * (cg[0] + mx), 0.5 * (cg[1] + my))
            h1 = _heading_on(cs[0], cs[1], j1[0], j1[1], sa)
            h2 = _heading_on(cg[0], cg[1], j2[0], j2[1], sa)
            out.append(
                (
                    a + mid + a,
                    [rho * _sweep(t0, h1, sa), rho * _sweep(h1, h2, -sa), rho * _sweep(h2, t1, sa)],
                )
            )
    return out


def c2c_words(start, goal, rho: float):
    """Every constructible six-word path between two poses: [(word, [3 lengths in metres]), ...]."""
    return _candidates(start, goal, rho)


def integrate(start, segments, rho: float) -> tuple[float, float, float]:
    """End pose after flying ``segments`` [(kind, length_m), ...] from ``start`` at radius ``rho``."""
    x, y, th = start
    for kind, length in segments:
        if kind == "S":
            x += length * math.cos(th)
            y += length * math.sin(th)
        else:
            s = _SIDE[kind]
            cx, cy = _centre(x, y, th, s, rho)
            th2 = th + s * length / rho
            x = cx + s * rho * math.sin(th2)
            y = cy - s * rho * math.cos(th2)
            th = th2
    return (x, y, th)


def c2c_reference(start, goal, rho: float, verify: bool = False):
    """Shortest six-word path: (length_m, word, [segment lengths in metres]).

    With ``verify`` every candidate is integrated and dropped unless it reaches ``goal``.
    """
    best = (math.inf, "", [0.0, 0.0, 0.0])
    scale = rho + abs(goal[0] - start[0]) + abs(goal[1] - start[1])
    for word, lens in _candidates(start, goal, rho):
        total = lens[0] + lens[1] + lens[2]
        if total >= best[0]:
            continue
        if verify:
            e = integrate(start, list(zip(word, lens)), rho)
            dth = abs(math.remainder(e[2] - goal[2], TAU))
            if math.hypot(e[0] - goal[0], e[1] - goal[1]) > 1e-8 * scale or dth > 1e-8:
                continue
        best = (total, word, lens)
    return best


def c2c_length(start, goal, rho: float) -> float:
    """Length (m) of the shortest six-word path (same geometry as :func:`c2c_reference`, lean)."""
    x0, y0, t0 = start
    x1, y1, t1 = goal
    sin, cos, atan2, hypot = math.sin, math.cos, math.atan2, math.hypot
    s0, c0, s1, c1 = rho * sin(t0), rho * cos(t0), rho * sin(t1), rho * cos(t1)
    # start/goal circle centres: left = p + (-s, c), right = p + (s, -c)
    lsx, lsy, rsx, rsy = x0 - s0, y0 + c0, x0 + s0, y0 - c0
    lgx, lgy, rgx, rgy = x1 - s1, y1 + c1, x1 + s1, y1 - c1
    best = math.inf
    tiny = ZERO * rho
    for side, ax, ay, bx, by in ((1.0, lsx, lsy, lgx, lgy), (-1.0, rsx, rsy, rgx, rgy)):
        vx, vy = bx - ax, by - ay
        dist = hypot(vx, vy)
        if dist < tiny:
            best = min(best, rho * _sweep(t0, t1, side))
            continue
        psi = atan2(vy, vx)
        best = min(best, rho * (_sweep(t0, psi, side) + _sweep(psi, t1, side)) + dist)
        if dist <= 4.0 * rho * (1.0 + DOMAIN):  # CCC on these two circles, middle circle both sides
            h = math.sqrt(max(4.0 * rho * rho - 0.25 * dist * dist, 0.0))
            ux, uy = vx / dist, vy / dist
            for e in (1.0, -1.0):
                mx = 0.5 * (ax + bx) - e * h * uy
                my = 0.5 * (ay + by) + e * h * ux
                h1 = _heading_on(ax, ay, 0.5 * (ax + mx), 0.5 * (ay + my), side)
                h2 = _heading_on(bx, by, 0.5 * (bx + mx), 0.5 * (by + my), side)
                tot = rho * (_sweep(t0, h1, side) + _sweep(h1, h2, -side) + _sweep(h2, t1, side))
                if tot < best:
                    best = tot
    for side, ax, ay, bx, by in ((1.0, lsx, lsy, rgx, rgy), (-1.0, rsx, rsy, lgx, lgy)):
        vx, vy = bx - ax, by - ay
        dist = hypot(vx, vy)
        # The full 2 rho, no slack: with the straight clipped to 0 a pair of circles short of
        # tangency by even 1e-14 relative gives a "path" that misses its goal, and near tangency
        # (the tiny CC optima of starts on the circle) the golden section finds such near misses
        # measurably shorter than any real path (1e-9..4e-9 of max(length, rho) in test_exact). The tangent case itself is still found, as the
        # CCC word with a vanishing (snapped) arc on the same circles.
        if dist < 2.0 * rho:
            continue
        straight = math.sqrt(max(dist * dist - 4.0 * rho * rho, 0.0))
        psi = atan2(vy, vx) + side * atan2(2.0 * rho, straight)
        tot = rho * (_sweep(t0, psi, side) + _sweep(psi, t1, -side)) + straight
        if tot < best:
            best = tot
    return best


# ------------------------------------------------------------------------------------------
# to a circle
# ------------------------------------------------------------------------------------------


def _circle_intersections(c1, r1, c2, r2):
    """Intersection points of two circles (0, 1 or 2 points; tangency within 1e-12 kept)."""
    dx, dy = c2[0] - c1[0], c2[1] - c1[1]
    d = math.hypot(dx, dy)
    if d == 0.0:
        return []
    a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    h2 = r1 * r1 - a * a
    if h2 < -1e-12 * max(r1, r2) ** 2:
        return []
    h = math.sqrt(max(h2, 0.0))
    bx, by = c1[0] + a * dx / d, c1[1] + a * dy / d
    return [(bx - h * dy / d, by + h * dx / d), (bx + h * dy / d, by - h * dx / d)]


def _exact_angles(start, center, r: float, rho: float) -> list[float]:
    """Arrival angles at which isolated or boundary optima can sit (see module docstring)."""
    x0, y0, t0 = start
    cx, cy = center
    finals = [abs(r - rho), r + rho]  # distances from the centre of a final arc tangent to the circle
    arcs = []  # candidate centres of the final arc
    angles = [math.atan2(y0 - cy, x0 - cx)]  # straight onto the circle / already on it
    for s in (1.0, -1.0):
        cs = _centre(x0, y0, t0, s, rho)
        arcs.append(cs)  # one arc from the start (C)
        for R in finals:  # CC: second arc touches the first and the circle
            arcs.extend(_circle_intersections(cs, 2.0 * rho, center, R))
        # SC: straight along the start heading, then the final arc
        ux, uy = math.cos(t0), math.sin(t0)
        wx, wy = x0 - s * rho * uy - cx, y0 + s * rho * ux - cy
        b = wx * ux + wy * uy
        for R in finals:
            disc = b * b - (wx * wx + wy * wy - R * R)
            if disc >= -1e-12 * R * R:
                for root in (-b + math.sqrt(max(disc, 0.0)), -b - math.sqrt(max(disc, 0.0))):
                    if root >= -1e-12 * rho:
                        arcs.append((wx + root * ux + cx, wy + root * uy + cy))
        # CSC whose straight passes through the centre: lines through the centre tangent to C1
        ex, ey = cs[0] - cx, cs[1] - cy
        dc = math.hypot(ex, ey)
        if dc >= rho:
            base = math.atan2(ey, ex)
            off = math.asin(min(rho / dc, 1.0)) if dc > 0 else 0.0
            for ang in (base + off, base - off):
                lx, ly = math.cos(ang), math.sin(ang)
                for R in finals:
                    if R < rho:
                        continue
                    along = math.sqrt(R * R - rho * rho)
                    for sa in (along, -along):
                        for sn in (rho, -rho):
                            arcs.append((cx + sa * lx - sn * ly, cy + sa * ly + sn * lx))
        # CS: a straight tangent to C1 and to the target circle; its contact point directly
        dx, dy = cx - cs[0], cy - cs[1]
        dd = dx * dx + dy * dy
        if dd > 0.0:
            for s1 in (1.0, -1.0):
                for s2 in (1.0, -1.0):
                    m = s2 * r - s1 * rho
                    disc = dd - m * m
                    if disc < -1e-12 * dd:
                        continue
                    q = math.sqrt(max(disc, 0.0))
                    for e in (1.0, -1.0):
                        nx = (m * dx - e * q * dy) / dd
                        ny = (m * dy + e * q * dx) / dd
                        angles.append(math.atan2(-s2 * ny, -s2 * nx))
    for mx, my in arcs:  # the final arc touches the circle on the line through both centres
        mx, my = mx - cx, my - cy
        if mx == 0.0 and my == 0.0:
            continue
        a = math.atan2(my, mx)
        angles.append(a)
        angles.append(a + math.pi)
    return angles


def _golden(f, a: float, b: float, fa_best: float, tol: float = 1e-13) -> float:
    """Smallest value of f seen while golden-section searching [a, b]."""
    best = fa_best
    c = b - PHI * (b - a)
    d = a + PHI * (b - a)
    fc, fd = f(c), f(d)
    best = min(best, fc, fd)
    while b - a > tol:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - PHI * (b - a)
            fc = f(c)
            best = min(best, fc)
        else:
            a, c, fc = c, d, fd
            d = a + PHI * (b - a)
            fd = f(d)
            best = min(best, fd)
    return best


def brute_force_one(start, center, radius: float, turn_radius: float, direction: str, grid: int = 720) -> float:
    """Shortest length (m) to the circle for one circulation direction ("cw" or "ccw")."""
    if direction not in ("cw", "ccw"):
        raise ValueError(direction)
    sd = 0.5 * math.pi if direction == "ccw" else -0.5 * math.pi
    r, rho = radius, turn_radius
    # work relative to the start (at the origin) so far-away coordinates cost no precision
    x0, y0, t0 = (float(v) for v in start)
    cx, cy = float(center[0]) - x0, float(center[1]) - y0
    start = (0.0, 0.0, t0)

    def f(phi: float) -> float:
        return c2c_length(start, (cx + r * math.cos(phi), cy + r * math.sin(phi), phi + sd), rho)

    step = TAU / grid
    phis = [i * step for i in range(grid)]
    vals = [f(p) for p in phis]
    best = min(vals)
    for i in range(grid):
        v = vals[i]
        if v <= vals[i - 1] and v <= vals[(i + 1) % grid]:
            best = _golden(f, phis[i] - step, phis[i] + step, best)
    for phi in _exact_angles(start, (cx, cy), r, rho):
        best = min(best, f(phi))
    return best


def brute_force_to_circle(start, center, radius: float, turn_radius: float, direction: str = "either", grid: int = 720) -> float:
    """Shortest Dubins length (m) from pose ``start`` to the circle (centre, radius), arriving
    tangentially in ``direction`` ("cw", "ccw" or "either" = the shorter of the two)."""
    if direction == "either":
        return min(
            brute_force_one(start, center, radius, turn_radius, "cw", grid),
            brute_force_one(start, center, radius, turn_radius, "ccw", grid),
        )
    return brute_force_one(start, center, radius, turn_radius, direction, grid)


# ------------------------------------------------------------------------------------------
# randomised problem suites
# ------------------------------------------------------------------------------------------

#: turn radius over circle radius: rho > r, rho = r, r/2 <= rho < r, rho < r/2
RATIO_REGIMES = ("rho>r", "rho=r", "rho<r", "rho<r/2")
#: where the start is: outside the circle, exactly on it, inside it
START_REGIMES = ("outside", "on", "inside")
DIRECTIONS = ("cw", "ccw", "either")


def random_suite(ratio: str, where: str, n: int, seed: int):
    """``n`` seeded random problems of one regime: list of dicts start, center, radius, turn_radius,
    direction. Centres anywhere in [-1e5, 1e5]^2 m, circle radii 3..1000 m, headings uniform."""
    import numpy as np

    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        r = float(10.0 ** rng.uniform(0.5, 3.0))
        if ratio == "rho>r":
            rho = r * float(rng.uniform(1.05, 4.0))
        elif ratio == "rho=r":
            rho = r
        elif ratio == "rho<r":
            rho = r * float(rng.uniform(0.5, 0.97))
        elif ratio == "rho<r/2":
            rho = r * float(rng.uniform(0.05, 0.48))
        else:
            raise ValueError(ratio)
        c = rng.uniform(-1e5, 1e5, 2)
        a = float(rng.uniform(0.0, TAU))
        if where == "outside":
            # half close range (within a few turn radii), half farther out
            extra = float(rng.uniform(0.0, 3.0)) if i % 2 else float(rng.uniform(3.0, 12.0))
            dist = r + extra * rho
        elif where == "on":
            dist = r
        elif where == "inside":
            dist = r * float(rng.uniform(0.0, 0.98))
        else:
            raise ValueError(where)
        start = (float(c[0] + dist * math.cos(a)), float(c[1] + dist * math.sin(a)), float(rng.uniform(-math.pi, math.pi)))
        out.append(
            {
                "start": start,
                "center": (float(c[0]), float(c[1])),
                "radius": r,
                "turn_radius": rho,
                "direction": DIRECTIONS[i % 3],
            }
        )
    return out
