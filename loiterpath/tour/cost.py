"""The true cost of a tour: the legs flown one after the other, each from where the last arrived.

A tour visits loiters in ``order`` with circulations ``sigmas`` (+1 ccw, -1 cw). Leg 0 is the
exact solver from the start pose to loiter order[0]. On loiter i the aircraft arrives at angle
alpha_i, flies its turns (2 pi r_i T_i), flies on an arc s_i (rad) and departs tangentially at
phi_i = alpha_i + sigma_i s_i; leg k is the exact solver from that departure pose to the next
circle, which fixes the next arrival. s_i is the 1-D optimum of r_i s + leg length (0 when
r_i >= turn radius: docs/tour.md). After the last loiter the tour holds there, or flies a last
leg to a return circle. Length = legs + turns + arcs; it depends on consecutive legs, not on a
matrix. Local frame x east, y north (m), math headings (rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .circle_poses import TWO_PI, angle_of, tangent_poses
from .legs import legs_after_arrival, solve_from_poses
from .loiters import Loiter


@dataclass(frozen=True)
class ReturnTo:
    """Where the tour ends when it returns: a loiter circle (``x_m``, ``y_m``, ``radius_m``) reached
    in either direction (ArduPlane's RTL loiters at home)."""

    x_m: float
    y_m: float
    radius_m: float


def _arrays(loiters: Sequence[Loiter]):
    cx = np.array([lo.x_m for lo in loiters])
    cy = np.array([lo.y_m for lo in loiters])
    r = np.array([lo.radius_m for lo in loiters])
    turns_m = np.array([lo.turns_m for lo in loiters])
    return cx, cy, r, turns_m


def tour_lengths(start: Sequence[float], loiters: Sequence[Loiter], orders, sigmas, turn_radius_m: float,
                 end: Optional[ReturnTo] = None) -> np.ndarray:
    """True lengths (m) of many tours at once: ``orders`` (m, K) loiter indices, ``sigmas`` (m, K)
    circulations, from the ``start`` pose (x, y, theta); K may be < len(loiters) (a partial tour,
    then no return leg). Legs are solved in lockstep, one batch per position."""
    orders = np.atleast_2d(np.asarray(orders, dtype=np.int64))
    sigmas = np.atleast_2d(np.asarray(sigmas, dtype=float))
    m, K = orders.shape
    cx, cy, r, turns_m = _arrays(loiters)
    rho = float(turn_radius_m)
    total = np.zeros(m)
    pose = np.tile(np.asarray(start, dtype=float), (m, 1))
    length, _, arrival = solve_from_poses(pose, cx[orders[:, 0]], cy[orders[:, 0]], r[orders[:, 0]], rho, sigmas[:, 0])
    total += length + turns_m[orders[:, 0]]
    for k in range(1, K):
        i, j = orders[:, k - 1], orders[:, k]
        legs = legs_after_arrival(arrival, cx[i], cy[i], r[i], sigmas[:, k - 1], cx[j], cy[j], r[j], sigmas[:, k], rho)
        s = np.mod(sigmas[:, k - 1] * (legs.departure - arrival), TWO_PI)
        s = np.where(s > TWO_PI - 1e-9, 0.0, s)
        total += r[i] * s + legs.length + turns_m[j]
        arrival = legs.arrival
    if end is not None and K == len(loiters):
        i = orders[:, -1]
        best = np.full(m, np.inf)
        for sg in (1.0, -1.0):
            legs = legs_after_arrival(arrival, cx[i], cy[i], r[i], sigmas[:, -1], end.x_m, end.y_m, end.radius_m, sg, rho)
            s = np.mod(sigmas[:, -1] * (legs.departure - arrival), TWO_PI)
            s = np.where(s > TWO_PI - 1e-9, 0.0, s)
            best = np.minimum(best, r[i] * s + legs.length)
        total += best
    return total


@dataclass(frozen=True)
class Visit:
    """One loiter of a flown tour: its index, circulation, arrival and departure angles (rad) and
    the arc flown between them beyond the turns (m)."""

    index: int
    direction: str
    arrival_rad: float
    departure_rad: float
    extra_arc_m: float


#: how far round (rad) beyond its arrival a loiter with turns is left at the earliest when the next
#: leg starts on a short arc, in the legs flown (:func:`tour_paths`): an autopilot counts the turns only
#: once it holds the circle, and left 13-32 deg late (simulator, 22 visits arriving on a turn the
#: other way), which made it loop the next leg's short first arc or fly an extra lap (100-200 m
#: off). Planned this late, it leaves on time. Only a first arc shorter than :data:`SHORT_ARC_RAD`
#: needs it (a 62 deg arc after a 31 deg late exit was still missed): a longer one, or a straight,
#: is joined late, not missed. The order is chosen without it.
EXIT_LAG_RAD = math.radians(40.0)
SHORT_ARC_RAD = math.radians(90.0)


def _departure(alpha: float, cx: float, cy: float, r: float, sg: float, targets, rho: float, lag: float):
    """(cost m, departure rad, arc flown on rad, next leg's free word) of the best departure at least
    ``lag`` rad beyond the arrival ``alpha`` towards one of ``targets`` (x, y, r, sigma)."""
    best = None
    for tx, ty, tr, ts in targets:
        legs = legs_after_arrival(alpha + sg * lag, cx, cy, r, sg, tx, ty, tr, ts, rho)
        s = float(np.mod(sg * (legs.departure[0] - alpha - sg * lag), TWO_PI))
        s = lag + (0.0 if s > TWO_PI - 1e-9 else s)
        cost = r * s + legs.length[0]
        if best is None or cost < best[0]:
            best = (cost, float(legs.departure[0]), s, str(legs.word[0]))
    return best


def tour_paths(start, loiters: Sequence[Loiter], order, sigmas, turn_radius_m: float,
               end: Optional[ReturnTo] = None, turning: Optional[str] = None, flyable: bool = True):
    """The legs of one tour as :class:`~loiterpath.dubins.DubinsPath` (leg 0 from the start, then
    one per loiter after the first, then the return leg if ``end``) and its :class:`Visit` list.
    ``turning`` "cw"/"ccw": the aircraft turns that way at the start, and leg 0 keeps that turn
    (:func:`~loiterpath.dubins.shortest_path_with_turn`); so does every leg that leaves a loiter
    (the loiter's turn): a reversal into a leg's first arc looped it (simulator, a 49 deg arc after
    a loiter). A loiter with turns whose next leg starts on an arc shorter than
    :data:`SHORT_ARC_RAD` is left at least :data:`EXIT_LAG_RAD` beyond its arrival. ``flyable`` False drops those two (leg 0's ``turning`` stays): the tour of :func:`tour_lengths`."""
    from ..dubins import shortest_path_to_circle, shortest_path_with_turn

    cx, cy, r, _ = _arrays(loiters)
    rho = float(turn_radius_m)
    order = [int(v) for v in order]
    sigmas = [float(v) for v in sigmas]
    name = {1.0: "ccw", -1.0: "cw"}
    paths = []
    visits = []
    pose = tuple(float(v) for v in start)
    turn = turning
    for k, (i, sg) in enumerate(zip(order, sigmas)):
        if turn is not None:
            p = shortest_path_with_turn(pose, (cx[i], cy[i]), r[i], rho, name[sg], turn)
        else:
            p = shortest_path_to_circle(pose, (cx[i], cy[i]), r[i], rho, name[sg])
        paths.append(p)
        ex, ey, _ = p.end
        alpha = float(angle_of(cx[i], cy[i], ex, ey))
        if k + 1 < len(order):
            j, sj = order[k + 1], sigmas[k + 1]
            targets = [(cx[j], cy[j], r[j], sj)]
        elif end is not None:
            targets = [(end.x_m, end.y_m, end.radius_m, 1.0), (end.x_m, end.y_m, end.radius_m, -1.0)]
        else:
            targets = []
        phi = alpha
        if targets:
            _, phi, s, _ = _departure(alpha, cx[i], cy[i], r[i], sg, targets, rho, 0.0)
            if flyable and loiters[i].turns > 0 and k + 1 < len(order):
                j = order[k + 1]
                nxt = shortest_path_with_turn(tuple(float(v) for v in tangent_poses(cx[i], cy[i], r[i], phi, sg)),
                                              (cx[j], cy[j]), r[j], rho, name[sigmas[k + 1]], name[sg])
                first = nxt.segments[0] if nxt.segments else None
                if first is not None and first.kind != "S" and first.length / rho < SHORT_ARC_RAD:
                    # a short first arc, which a late exit would miss: leave late enough to be on time
                    _, phi, s, _ = _departure(alpha, cx[i], cy[i], r[i], sg, targets, rho, EXIT_LAG_RAD)
        else:
            s = 0.0
        visits.append(Visit(index=i, direction=name[sg], arrival_rad=alpha, departure_rad=phi,
                            extra_arc_m=float(r[i] * s)))
        # on the circle the aircraft banks the loiter's way; through a 0-turn visit the legs are one
        # path, whose reversals the encoding handles as any path's (keeping the last arc's turn
        # there cost up to a whole extra turn)
        turn = name[sg] if flyable and (s > 0.0 or loiters[i].turns > 0) else None
        pose = tuple(float(v) for v in tangent_poses(cx[i], cy[i], r[i], phi, sg))
    if end is not None and order:
        back = (shortest_path_to_circle if turn is None else
                lambda *a: shortest_path_with_turn(*a, turn))(pose, (end.x_m, end.y_m), end.radius_m, rho, "either")
        paths.append(back)
    return tuple(paths), tuple(visits)
