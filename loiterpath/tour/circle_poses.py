"""Poses on a loiter circle: the tangent pose at an angle, and the angle of a point.

Local frame x east, y north (m); angles (rad) measured at the circle's centre from +x, CCW; a
circulation sigma is +1 for "ccw", -1 for "cw" (seen from above).
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi
SIGMA = {"ccw": 1.0, "cw": -1.0}


def tangent_poses(cx, cy, r, phi, sigma) -> np.ndarray:
    """Poses (n, 3) x, y, theta on circles (``cx``, ``cy``, radius ``r`` m) at angles ``phi`` (rad),
    heading along the circle in circulation ``sigma`` (+1 ccw, -1 cw); arrays broadcast."""
    cx, cy, r, phi, sigma = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (cx, cy, r, phi, sigma)))
    out = np.empty(cx.shape + (3,))
    out[..., 0] = cx + r * np.cos(phi)
    out[..., 1] = cy + r * np.sin(phi)
    out[..., 2] = np.mod(phi + sigma * (0.5 * math.pi), TWO_PI)
    return out


def angle_of(cx, cy, x, y):
    """Angle (rad, in [0, 2 pi)) of the point (``x``, ``y``) seen from the centre (``cx``, ``cy``)."""
    return np.mod(np.arctan2(np.asarray(y) - cy, np.asarray(x) - cx), TWO_PI)


def swept(phi_from, phi_to, sigma):
    """Angle (rad, in [0, 2 pi)) flown from ``phi_from`` to ``phi_to`` circulating ``sigma``."""
    return np.mod(sigma * (np.asarray(phi_to) - np.asarray(phi_from)), TWO_PI)
