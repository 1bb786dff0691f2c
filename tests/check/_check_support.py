"""Shared helpers of the checker's tests: hand-built paths and synthetic loiter tracks."""

from __future__ import annotations

import math

import numpy as np

from loiterpath.check import Track
from loiterpath.dubins.path import DubinsPath, Segment
from loiterpath.geo import LocalFrame
from loiterpath.mission.loiter_model import LoiterModel

RHO = 50.0
R = 100.0


def sls_path(direction: str = "ccw") -> DubinsPath:
    """S 400 m east, a quarter turn, S 600 m north/south onto the circle of radius R at (+-R, 0)."""
    if direction == "ccw":
        # arrive at (100, 0) heading north: tangent of a ccw circle there
        return DubinsPath((-350.0, -650.0, 0.0), (Segment("S", 400.0), Segment("L", RHO * math.pi / 2),
                                                   Segment("S", 600.0)), RHO, "ccw")
    # mirror in x: arrive at (-100, 0) heading north, tangent of a cw circle there
    return DubinsPath((350.0, -650.0, math.pi), (Segment("S", 400.0), Segment("R", RHO * math.pi / 2),
                                                  Segment("S", 600.0)), RHO, "cw")


CENTRE = (-35.363262, 149.165237)
HOME_AMSL = 584.0
ALT = 100.0


def loiter_track(flown_radii, turns=3.0, v=23.5, dt=0.2, direction="ccw", noise=0.0, seed=1, transition_s=25.0,
                 lead_in=True, with_amsl=True) -> Track:
    """Circles of the given radii about CENTRE, joined by spirals, after a straight lead-in."""
    k = 1.0 if direction == "ccw" else -1.0
    ts, rs = [0.0], [None]
    t_parts, r_parts = [], []
    t = 0.0
    for i, R in enumerate(flown_radii):
        if i:
            tt = np.arange(0.0, transition_s, dt)
            t_parts.append(t + tt)
            r_parts.append(flown_radii[i - 1] + (R - flown_radii[i - 1]) * tt / transition_s)
            t += transition_s
        dur = turns * 2 * math.pi * R / v
        tt = np.arange(0.0, dur, dt)
        t_parts.append(t + tt)
        r_parts.append(np.full(tt.size, float(R)))
        t += dur
    tc = np.concatenate(t_parts)
    rc = np.concatenate(r_parts)
    phi = np.cumsum(np.concatenate([[0.0], k * v * np.diff(tc) / rc[1:]]))
    x, y = rc * np.cos(phi), rc * np.sin(phi)
    if lead_in:
        tl = np.arange(-60.0, 0.0, dt)
        xl = np.full(tl.size, x[0])
        yl = y[0] + k * v * tl  # flying towards the circle's tangent point
        tc, x, y = np.concatenate([tl, tc]), np.concatenate([xl, x]), np.concatenate([yl, y])
    if noise:
        rng = np.random.default_rng(seed)
        x = x + rng.normal(0, noise, x.size)
        y = y + rng.normal(0, noise, y.size)
    lat, lon = LocalFrame(*CENTRE).to_geodetic(x, y)
    alt = np.full(tc.size, ALT)
    return Track(tc + 100.0, lat, lon, alt, None, np.full(tc.size, v), alt + HOME_AMSL if with_amsl else None,
                 source="synthetic-loiters")


TRUE = LoiterModel(gain=0.927, offset_m=17.2)


def flown(cmds):
    return [TRUE.flown_radius(c, HOME_AMSL + ALT) for c in cmds]
