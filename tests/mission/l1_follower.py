"""A deliberately simple L1 waypoint follower for tests (not ArduPlane's code, the same idea).

Kinematic unicycle at constant speed ``V`` (m/s): heading rate = lateral acceleration / V, the
lateral acceleration bank-limited to ``g tan(bank)`` and reached through a first-order roll lag.
Guidance is the L1 law (Park, Deyst & How 2004): steer at the point of the current leg ``L1``
metres from the aircraft, ``a = 2 V^2 / L1 * sin(eta)``. A waypoint is done when the aircraft is
within ``min(wp_radius, L1) * turn / 90 deg`` of it (the ArduPlane rule) or past the line through
it perpendicular to the leg. Local frame, metres.
"""

from __future__ import annotations

import math

import numpy as np

G = 9.80665


def follow(start, waypoints_xy, *, speed_ms=22.0, l1_period_s=15.0, l1_damping=0.75, bank_deg=65.0,
           wp_radius_m=50.0, roll_tau_s=0.3, dt_s=0.1, max_time_s=None):
    """Fly ``waypoints_xy`` (n, 2) from ``start`` (x, y, theta); returns the (m, 2) track."""
    x, y, psi = (float(v) for v in start)
    wps = np.asarray(waypoints_xy, dtype=float)
    l1 = l1_damping * l1_period_s * speed_ms / math.pi
    a_max = G * math.tan(math.radians(bank_deg))
    prev = np.array([x, y])
    idx = 0
    a_lat = 0.0
    track = [(x, y)]
    total = sum(np.hypot(*np.diff(np.vstack([prev, wps]), axis=0).T))
    t_end = max_time_s if max_time_s is not None else 3.0 * total / speed_ms + 60.0
    t = 0.0
    while idx < len(wps) and t < t_end:
        target = wps[idx]
        leg = target - prev
        leg_len = float(np.hypot(*leg))
        u = leg / leg_len if leg_len > 1e-9 else np.array([math.cos(psi), math.sin(psi)])
        pos = np.array([x, y])
        # turn angle at this waypoint (for the acceptance distance)
        if idx + 1 < len(wps):
            nxt = wps[idx + 1] - target
            turn = abs(math.degrees(math.atan2(u[0] * nxt[1] - u[1] * nxt[0], u @ nxt)))
        else:
            turn = 0.0
        accept = min(wp_radius_m, l1) * min(turn, 90.0) / 90.0
        rel = pos - target
        if float(np.hypot(*rel)) <= accept or float(rel @ u) >= 0.0:
            prev = target
            idx += 1
            continue
        # L1 reference point: on the leg line, L1 from the aircraft, ahead of its projection
        along = float((pos - prev) @ u)
        cross = float(u[0] * (pos - prev)[1] - u[1] * (pos - prev)[0])
        ahead = math.sqrt(max(l1 * l1 - cross * cross, 0.0))
        ref = prev + u * (along + ahead)
        d = ref - pos
        eta = math.atan2(d[1], d[0]) - psi
        eta = (eta + math.pi) % (2.0 * math.pi) - math.pi
        eta = max(-math.pi / 2, min(math.pi / 2, eta))
        a_cmd = max(-a_max, min(a_max, 2.0 * speed_ms ** 2 / l1 * math.sin(eta)))
        a_lat += (a_cmd - a_lat) * min(1.0, dt_s / roll_tau_s)
        psi += a_lat / speed_ms * dt_s
        x += speed_ms * math.cos(psi) * dt_s
        y += speed_ms * math.sin(psi) * dt_s
        t += dt_s
        track.append((x, y))
    return np.asarray(track)


def deviation_from_path(track_xy, path, step_m=1.0) -> np.ndarray:
    """Distance (m) from each track point to the nearest point of ``path`` (densely sampled)."""
    pts = path.sample(step_m)[:, :2]
    d = np.empty(len(track_xy))
    for i in range(0, len(track_xy), 512):
        chunk = track_xy[i:i + 512]
        dist = np.hypot(chunk[:, None, 0] - pts[None, :, 0], chunk[:, None, 1] - pts[None, :, 1])
        d[i:i + 512] = dist.min(axis=1)
    return d
