"""The cost matrix of a tour over states (loiter, circulation): lower bounds of every leg.

Entry (a, b) is the best departure anywhere on a's circle to b's (:func:`.legs.free_departure_legs`),
a lower bound of the leg a -> b whatever the arrival on a; the start row is exact (the solver
from the start pose); the end column is the free departure to the return circle (0 when holding).
For many loiters only the ``neighbours`` nearest (by the distance between circles) get exact
entries; the others get that distance plus pi turn radii (an estimate, flagged in ``exact``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .cost import ReturnTo
from .legs import free_departure_legs, solve_from_poses
from .loiters import Loiter


@dataclass(frozen=True)
class CostMatrix:
    """``sensor`` (S,) loiter of each state, ``sigma`` (S,) its circulation; ``leg`` (S, S) m (inf
    within a loiter), ``start`` (S,) m, ``end`` (S,) m; ``exact`` (S, S) bool: computed exactly."""

    sensor: np.ndarray
    sigma: np.ndarray
    leg: np.ndarray
    start: np.ndarray
    end: np.ndarray
    exact: np.ndarray


def states_of(loiters: Sequence[Loiter]) -> tuple[np.ndarray, np.ndarray]:
    sensor, sigma = [], []
    for i, lo in enumerate(loiters):
        for sg in lo.sigmas:
            sensor.append(i)
            sigma.append(sg)
    return np.array(sensor, dtype=np.int64), np.array(sigma)


def gap_between_circles(loiters: Sequence[Loiter]) -> np.ndarray:
    """(N, N) distance (m) between the circles (centre distance minus both radii, >= 0)."""
    c = np.array([[lo.x_m, lo.y_m] for lo in loiters])
    r = np.array([lo.radius_m for lo in loiters])
    d = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    return np.maximum(d - r[:, None] - r[None, :], 0.0)


def cost_matrix(start: Sequence[float], loiters: Sequence[Loiter], turn_radius_m: float,
                end: Optional[ReturnTo] = None, *, neighbours: Optional[int] = None,
                breakpoints: bool = True) -> CostMatrix:
    """The :class:`CostMatrix` from the ``start`` pose (x, y, theta) over ``loiters`` at
    ``turn_radius_m``; ``neighbours``: exact entries only to that many nearest loiters (None: all)."""
    sensor, sigma = states_of(loiters)
    S = sensor.shape[0]
    n = len(loiters)
    cx = np.array([lo.x_m for lo in loiters])[sensor]
    cy = np.array([lo.y_m for lo in loiters])[sensor]
    r = np.array([lo.radius_m for lo in loiters])[sensor]
    rho = float(turn_radius_m)
    gap = gap_between_circles(loiters)
    if neighbours is None or neighbours >= n - 1:
        near = np.ones((n, n), dtype=bool)
    else:
        idx = np.argsort(gap + np.diag(np.full(n, np.inf)), axis=1)[:, :neighbours]
        near = np.zeros((n, n), dtype=bool)
        near[np.repeat(np.arange(n), neighbours), idx.ravel()] = True
    np.fill_diagonal(near, False)
    exact = near[sensor][:, sensor]
    leg = gap[sensor][:, sensor] + math.pi * rho
    a, b = np.nonzero(exact)
    if a.size:
        legs = free_departure_legs(cx[a], cy[a], r[a], sigma[a], cx[b], cy[b], r[b], sigma[b], rho,
                                   breakpoints=breakpoints)
        leg[a, b] = legs.length
    leg[sensor[:, None] == sensor[None, :]] = np.inf
    st = np.tile(np.asarray(start, dtype=float), (S, 1))
    start_cost, _, _ = solve_from_poses(st, cx, cy, r, rho, sigma, ends=False)
    if end is None:
        end_cost = np.zeros(S)
    else:
        end_cost = np.full(S, np.inf)
        for sg in (1.0, -1.0):
            e = free_departure_legs(cx, cy, r, sigma, end.x_m, end.y_m, end.radius_m, sg, rho,
                                    breakpoints=breakpoints)
            end_cost = np.minimum(end_cost, e.length)
    return CostMatrix(sensor=sensor, sigma=sigma, leg=leg, start=start_cost, end=end_cost, exact=exact)
