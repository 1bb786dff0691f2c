"""The ``waypoints`` encoding: where along a Dubins path to put NAV_WAYPOINTs, and at what altitude.

Local frame: x east, y north, metres; ``s`` is arc length along the path from its start (m).

Spacing. A waypoint list is flown as straight legs between waypoints, so an arc of radius ``rho``
sampled every ``ds`` metres is replaced by chords whose worst deviation (the sagitta) is
``rho * (1 - cos(ds / (2 rho)))``. The arc step is the largest that keeps this within the chord
tolerance: ``ds = 2 rho acos(1 - tol / rho)``. An L1 follower, though, only ever steers at a point
``L1`` ahead on its *current* leg; legs much shorter than ``L1`` make it chase its own leg switches
and it falls outside the turn. The SITL figures show it (49 m arcs in 25 m steps: 9-34 m RMS;
30 m arcs in 10 m steps: worse, 27-50 m RMS), and so does the follower in
``tests/mission/l1_follower.py`` (on 39 m turns: max deviation 39 m with 25 m steps, 31 m with
0.75 L1 steps). So the arc step is at least ``ARC_STEP_L1_FRACTION * L1`` when the L1 distance
is known, and at most a quarter turn; each arc is cut into equal pieces no longer than that. Straights need no interior points. Every junction
between segments is a waypoint, and the last waypoint is the arrival point on the target circle.
ArduPlane switches to the next leg ``min(WP_RADIUS, L1) * turn / 90 deg`` before a waypoint, so
it cuts inside each one; a small chord tolerance keeps the turn per waypoint (``ds / rho``
radians) and with it that early switch small.

Resolution. No two waypoints are closer than ``min_spacing_m``: ArduPlane steps its mission at
10 Hz and checks a waypoint once per step, so a leg shorter than about two steps of flight is
not resolved (it is passed before it is seen); :func:`default_min_spacing_m` gives
``max(2 m, 2 * 0.1 s * groundspeed)``. Interior arc points are thinned first; a junction closer
than that to the previous waypoint (a segment shorter than the resolution) is dropped, never the
arrival point. The start of the path (the aircraft) is not a waypoint.

Altitude. The altitude ramps linearly with ``s`` from the start altitude to the loiter altitude
over the whole path when that needs at most the climb (or descent) gradient limit; otherwise it
changes at the limit and the path ends short of the loiter altitude: the loiter absorbs the rest
and :attr:`Sampling.notes` says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..dubins.path import DubinsPath
from ..errors import InputError

#: Default chord (cross-track) tolerance, metres.
DEFAULT_CHORD_TOLERANCE_M = 2.0
#: ArduPlane's mission update period (s): AP_Mission::update runs at 10 Hz in Plane.
MISSION_UPDATE_PERIOD_S = 0.1
#: Default climb and descent gradient limit (m of height per m along the path).
DEFAULT_MAX_CLIMB_GRADIENT = 0.1
#: Shortest arc step as a fraction of the L1 distance (module docstring).
ARC_STEP_L1_FRACTION = 0.75


def default_min_spacing_m(groundspeed_ms: float) -> float:
    """Closest two waypoints should be (m): two mission steps of flight, at least 2 m."""
    return max(2.0, 2.0 * MISSION_UPDATE_PERIOD_S * float(groundspeed_ms))


def arc_spacing_m(turn_radius_m: float, tolerance_m: float, l1_distance_m: float | None = None) -> float:
    """Arc step (m) for an arc of ``turn_radius_m``: the longest whose chord stays within
    ``tolerance_m``, ``2 rho acos(1 - tol/rho)``, but at least ``ARC_STEP_L1_FRACTION * L1`` when
    ``l1_distance_m`` is given; never more than a quarter turn (``pi rho / 2``).
    """
    rho = float(turn_radius_m)
    tol = float(tolerance_m)
    if not (math.isfinite(rho) and rho > 0):
        raise InputError(f"turn radius must be > 0, got {turn_radius_m!r}")
    if not (math.isfinite(tol) and tol > 0):
        raise InputError(f"chord tolerance must be > 0 m, got {tolerance_m!r}")
    quarter = math.pi * rho / 2.0
    if tol >= rho * (1.0 - math.cos(math.pi / 4.0)):
        return quarter
    step = 2.0 * rho * math.acos(1.0 - tol / rho)
    if l1_distance_m is not None:
        step = max(step, ARC_STEP_L1_FRACTION * float(l1_distance_m))
    return min(step, quarter)


def altitude_profile(s_m, length_m: float, start_alt_m: float, target_alt_m: float,
                     max_climb_gradient: float = DEFAULT_MAX_CLIMB_GRADIENT,
                     max_descent_gradient: float | None = None):
    """Altitudes (m, same datum as the inputs) at arc lengths ``s_m`` and whether the target is reached.

    Returns ``(alt, reached, gradient)``: a linear ramp over ``length_m`` if it needs at most the
    gradient limit, else a ramp at the limit that stops short (``reached`` False).
    """
    s = np.asarray(s_m, dtype=float)
    dh = float(target_alt_m) - float(start_alt_m)
    limit = max_climb_gradient if dh >= 0 else (max_climb_gradient if max_descent_gradient is None
                                                else max_descent_gradient)
    limit = float(limit)
    if dh == 0.0:
        return np.full(s.shape, float(start_alt_m)), True, 0.0
    needed = abs(dh) / length_m if length_m > 0 else math.inf
    if needed <= limit * (1.0 + 1e-12):
        grad = math.copysign(needed, dh)
        return float(start_alt_m) + grad * np.clip(s, 0.0, length_m), True, grad
    grad = math.copysign(limit, dh)
    return float(start_alt_m) + grad * np.clip(s, 0.0, length_m), False, grad


@dataclass(frozen=True)
class Sampling:
    """Waypoints of the ``waypoints`` encoding in flight order (local frame, metres).

    ``s_m`` arc length of each, ``xy_m`` (n, 2) position, ``alt_m`` altitude (same datum as the
    start and loiter altitudes), ``is_junction`` True at segment ends (the last is the arrival).
    ``arc_step_m`` is the arc spacing bound used, ``min_spacing_m`` the resolution bound,
    ``altitude_reached`` whether the last waypoint is at the loiter altitude.
    """

    s_m: np.ndarray
    xy_m: np.ndarray
    alt_m: np.ndarray
    is_junction: np.ndarray
    arc_step_m: float
    min_spacing_m: float
    altitude_reached: bool
    notes: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.s_m.size)


def sample_stations(path: DubinsPath, tolerance_m: float = DEFAULT_CHORD_TOLERANCE_M,
                    min_spacing_m: float = 2.0,
                    l1_distance_m: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Arc lengths (m) of the waypoints along ``path`` and which are junctions; also the arc step.

    See the module docstring for the rules. The start (s = 0) is not included; the end always is.
    """
    length = path.length
    if length <= 0.0:
        return np.array([0.0]), np.array([True]), 0.0
    step = arc_spacing_m(path.turn_radius, tolerance_m, l1_distance_m)
    step = max(step, float(min_spacing_m))
    s_list: list[float] = []
    j_list: list[bool] = []
    s0 = 0.0
    for seg in path.segments:
        ell = seg.length
        if seg.kind != "S" and ell > 0:
            n = max(1, math.ceil(ell / step - 1e-9))
            if ell / n < min_spacing_m:
                n = max(1, int(ell // min_spacing_m))
            for k in range(1, n):
                s_list.append(s0 + ell * k / n)
                j_list.append(False)
        s0 += ell
        s_list.append(s0)
        j_list.append(True)
    s_all = np.asarray(s_list)
    j_all = np.asarray(j_list)
    s_all[-1] = length
    return s_all, j_all, step


def _thin(xy: np.ndarray, start_xy: np.ndarray, min_spacing: float) -> np.ndarray:
    """Indices to keep so consecutive waypoints (and the first vs the start) are >= min_spacing."""
    n = xy.shape[0]
    keep: list[int] = []
    last = start_xy
    for i in range(n):
        final = i == n - 1
        d = float(np.hypot(*(xy[i] - last)))
        if d >= min_spacing:
            keep.append(i)
            last = xy[i]
            continue
        if not final:
            continue  # too close: drop it (interior point or a junction of a tiny segment)
        # the arrival point is always kept: drop earlier points it crowds
        while keep and float(np.hypot(*(xy[i] - xy[keep[-1]]))) < min_spacing:
            keep.pop()
        keep.append(i)
    return np.asarray(keep, dtype=int)


def sample_waypoints(path: DubinsPath, *, start_alt_m: float, target_alt_m: float,
                     tolerance_m: float = DEFAULT_CHORD_TOLERANCE_M, min_spacing_m: float = 2.0,
                     max_climb_gradient: float = DEFAULT_MAX_CLIMB_GRADIENT,
                     max_descent_gradient: float | None = None,
                     l1_distance_m: float | None = None) -> Sampling:
    """Sample ``path`` into waypoints for the ``waypoints`` encoding (module docstring).

    Altitudes in metres (any one datum), ``tolerance_m`` the chord tolerance, ``min_spacing_m``
    the closest two waypoints may be, ``l1_distance_m`` the autopilot's L1 distance (m) if known.
    """
    if not (math.isfinite(min_spacing_m) and min_spacing_m > 0):
        raise InputError(f"min_spacing_m must be > 0, got {min_spacing_m!r}")
    s, junction, step = sample_stations(path, tolerance_m, min_spacing_m, l1_distance_m)
    xy = path.pose_at(s)[:, :2]
    keep = _thin(xy, np.asarray(path.start[:2]), min_spacing_m)
    s, xy, junction = s[keep], xy[keep], junction[keep]
    junction[-1] = True
    alt, reached, grad = altitude_profile(s, path.length, start_alt_m, target_alt_m,
                                          max_climb_gradient, max_descent_gradient)
    notes = []
    if not reached:
        notes.append(altitude_note(path.length, start_alt_m, target_alt_m, float(alt[-1]), grad))
    for arr in (s, xy, alt, junction):
        arr.setflags(write=False)
    return Sampling(s, xy, alt, junction, step, float(min_spacing_m), reached, tuple(notes))


def altitude_note(length_m: float, start_alt_m: float, target_alt_m: float, end_alt_m: float,
                  gradient: float) -> str:
    """The plan note for a path too short for its altitude change."""
    verb = "climb" if target_alt_m > start_alt_m else "descend"
    return (f"path too short to {verb} from {start_alt_m:.0f} m to {target_alt_m:.0f} m at a "
            f"{abs(gradient) * 100:.0f} % gradient over {length_m:.0f} m: it arrives at "
            f"{end_alt_m:.0f} m and the loiter {verb}s the remaining {abs(target_alt_m - end_alt_m):.0f} m")
