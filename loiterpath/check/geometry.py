"""Exact distances from many points to a Dubins path and to a circle, vectorised.

Frame: the Plan's local frame, x east, y north, metres; the loiter circle is centred on (0, 0).
"""

from __future__ import annotations

import math

import numpy as np

from ..dubins.path import TWO_PI, DubinsPath, tangent_heading  # noqa: F401  (tangent_heading: part of this module)


#: Length (m) of the lead-in: the start pose's tangent extended backwards, counted as on the path.
#: A ground station plans from a pose predicted slightly ahead of the aircraft (loiterpath.fly
#: leads by 15 m plus the latency error), so at the mission start the aircraft is on that line,
#: behind the path's first point; its distance to the path there is the lateral offset from the
#: line, not the along-track gap.
LEAD_IN_M = 100.0


def distance_to_path(path: DubinsPath, x: np.ndarray, y: np.ndarray,
                     lead_in_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) of each point to the continuous path, and the arc length (m) of its nearest point.

    Exact for every straight segment (projection clamped to the segment) and every arc (radial
    distance when the point's bearing from the arc centre falls within the arc's sweep, otherwise the
    nearer end point); the minimum over segments. The path is preceded by a straight lead-in of
    ``lead_in_m`` along the start heading (arc length 0 for points nearest to it; 0 = none). A path
    without segments is its start point (and its lead-in).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    best = np.full(x.shape, np.inf)
    best_s = np.zeros(x.shape)
    x0, y0, th0 = path.start
    if lead_in_m > 0.0:
        c, s = math.cos(th0), math.sin(th0)
        u = np.clip((x - x0) * c + (y - y0) * s, -float(lead_in_m), 0.0)
        best = np.hypot(x - (x0 + u * c), y - (y0 + u * s))
    if not path.segments:
        return np.minimum(best, np.hypot(x - x0, y - y0)), best_s
    s0 = 0.0
    rho = path.turn_radius
    for seg, pose, centre in zip(path.segments, path.junctions, path.arc_centers()):
        px, py, th = pose
        L = seg.length
        if centre is None:
            c, s = math.cos(th), math.sin(th)
            u = np.clip((x - px) * c + (y - py) * s, 0.0, L)
            d = np.hypot(x - (px + u * c), y - (py + u * s))
            along = s0 + u
        else:
            cx, cy = centre
            k = 1.0 if seg.kind == "L" else -1.0
            a0 = math.atan2(py - cy, px - cx)
            sweep = L / rho
            rel = np.mod(k * (np.arctan2(y - cy, x - cx) - a0), TWO_PI)
            inside = rel <= sweep
            r = np.hypot(x - cx, y - cy)
            d_in = np.abs(r - rho)
            ex, ey = _arc_end(cx, cy, a0, k, sweep, rho)
            d_start = np.hypot(x - px, y - py)
            d_end = np.hypot(x - ex, y - ey)
            use_end = d_end < d_start
            d = np.where(inside, d_in, np.where(use_end, d_end, d_start))
            along = s0 + np.where(inside, rel * rho, np.where(use_end, L, 0.0))
        closer = d < best
        best = np.where(closer, d, best)
        best_s = np.where(closer, along, best_s)
        s0 += L
    return best, best_s


def _arc_end(cx: float, cy: float, a0: float, k: float, sweep: float, rho: float) -> tuple[float, float]:
    a1 = a0 + k * sweep
    return cx + rho * math.cos(a1), cy + rho * math.sin(a1)


def polar(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) from the circle centre (0, 0) and bearing (rad, math convention) of each point."""
    return np.hypot(x, y), np.arctan2(y, x)


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return np.mod(np.asarray(a) + math.pi, TWO_PI) - math.pi
