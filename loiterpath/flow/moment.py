"""Choose the hand-over moment and predict the aircraft's pose there, on what it is known to fly.

Until the switch the aircraft flies what it flies now, undisturbed: its hold circle, or its
current leg. So the pose at a moment a few seconds ahead is a prediction along that trajectory:

- a hold (the recent track spans at least :data:`HOLD_MIN_ARC_DEG` of a circle that fits it within
  :data:`HOLD_FIT_RMS_M`): along the fitted circle, at the ground speed the air speed and the wind
  give on each tangent (``w.t + sqrt(V^2 - (w x t)^2)``), so a hold in wind is predicted right;
- otherwise: a constant-curvature arc at the measured ground speed and course rate (a straight line
  below 0.5 deg/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

from ..errors import InputError
from ..geo import WGS84, LocalFrame
from .observe import AircraftState, VehicleClock

HOLD_MIN_ARC_DEG = 60.0
#: a turn slower than this (deg/s; about 7 deg of bank at 23 m/s) is no turn to keep: reversing it costs little
TURNING_MIN_DPS = 3.0
HOLD_FIT_RMS_M = 4.0
_STEP_S = 0.05


@dataclass(frozen=True)
class PredictedPose:
    """Dead-reckoned pose ``horizon_s`` vehicle seconds after the state."""

    lat_deg: float
    lon_deg: float
    alt_rel_m: float
    heading_deg: float
    horizon_s: float
    how: str = "constant turn"  # "hold circle", "constant turn" or "straight"
    turning: Optional[str] = None  # "cw"/"ccw": the way it turns then (None: straight or nearly)


@dataclass(frozen=True)
class HoldCircle:
    """A circle fitted to the recent track: centre (WGS84 deg), radius (m), ``cw`` as seen from above."""

    lat_deg: float
    lon_deg: float
    radius_m: float
    cw: bool
    rms_m: float
    arc_deg: float


@dataclass(frozen=True)
class HandoverMoment:
    """When the new mission is to become active (wall and vehicle clock, s) and the pose then."""

    wall_s: float
    vehicle_s: float
    pose: PredictedPose
    lead_wall_s: float  # how far ahead of the choice it was placed


def predict_pose(lat_deg: float, lon_deg: float, alt_rel_m: float, course_deg: float,
                 groundspeed_ms: float, turn_rate_dps: float, horizon_s: float) -> PredictedPose:
    """Dead-reckon along a constant-curvature arc (or a straight line below 0.5 deg/s) on WGS84."""
    if horizon_s < 0 or not math.isfinite(horizon_s):
        raise InputError(f"prediction horizon must be >= 0 s, got {horizon_s!r}")
    v = max(groundspeed_ms, 0.0)
    if abs(turn_rate_dps) < 0.5 or v < 0.5:
        dist = v * horizon_s
        lon2, lat2, _ = WGS84.fwd(lon_deg, lat_deg, course_deg, dist) if dist > 0 else (lon_deg, lat_deg, 0)
        return PredictedPose(float(lat2), float(lon2), alt_rel_m, course_deg % 360.0, horizon_s, "straight")
    w = math.radians(turn_rate_dps)
    dpsi = w * horizon_s  # course change (rad), positive = right
    c0 = math.radians(course_deg)
    north = (math.sin(c0 + dpsi) - math.sin(c0)) * v / w
    east = (-math.cos(c0 + dpsi) + math.cos(c0)) * v / w
    dist = math.hypot(north, east)
    az = math.degrees(math.atan2(east, north))
    lon2, lat2, _ = WGS84.fwd(lon_deg, lat_deg, az, dist) if dist > 1e-6 else (lon_deg, lat_deg, 0)
    turning = None if abs(turn_rate_dps) < TURNING_MIN_DPS else ("cw" if turn_rate_dps > 0 else "ccw")
    return PredictedPose(float(lat2), float(lon2), alt_rel_m, (course_deg + math.degrees(dpsi)) % 360.0,
                         horizon_s, "constant turn", turning)


def fit_hold(samples: Sequence[Any]) -> Optional[HoldCircle]:
    """The circle the recent samples fly (algebraic least squares), or None when they are no hold:
    too little arc, a poor fit, or turns both ways."""
    if len(samples) < 8:
        return None
    ref = samples[-1]
    frame = LocalFrame(ref.lat_deg, ref.lon_deg)
    x, y = frame.to_local(np.array([s.lat_deg for s in samples]), np.array([s.lon_deg for s in samples]))
    x, y = np.asarray(x, float), np.asarray(y, float)
    a = np.column_stack([x, y, np.ones_like(x)])
    b = -(x * x + y * y)
    try:
        (d, e, f), *_ = np.linalg.lstsq(a, b, rcond=None)
    except np.linalg.LinAlgError:
        return None
    cx, cy = -d / 2.0, -e / 2.0
    r2 = cx * cx + cy * cy - f
    if not (np.isfinite(r2) and r2 > 1.0):
        return None
    r = math.sqrt(r2)
    resid = np.hypot(x - cx, y - cy) - r
    rms = float(np.sqrt(np.mean(resid * resid)))
    ang = np.unwrap(np.arctan2(y - cy, x - cx))
    steps = np.diff(ang)
    if np.any(steps > 0) and np.any(steps < 0) and min(np.sum(steps > 0), np.sum(steps < 0)) > 1:
        return None
    arc = float(np.degrees(abs(ang[-1] - ang[0])))
    if arc < HOLD_MIN_ARC_DEG or rms > HOLD_FIT_RMS_M:
        return None
    lat, lon = frame.to_geodetic(cx, cy)
    return HoldCircle(float(lat), float(lon), r, cw=bool(ang[-1] < ang[0]), rms_m=rms, arc_deg=arc)


def _tangent_groundspeed(heading_rad: float, airspeed: float, wind: tuple[float, float]) -> float:
    """Ground speed along the unit tangent at math heading ``heading_rad`` with the air's velocity ``wind``."""
    tx, ty = math.cos(heading_rad), math.sin(heading_rad)
    along = wind[0] * tx + wind[1] * ty
    cross = wind[0] * ty - wind[1] * tx
    return along + math.sqrt(max(airspeed * airspeed - cross * cross, 0.0))


def _advance_on_hold(phi: float, sign: float, dt: float, radius_m: float, airspeed_ms: float,
                     wind_ms: tuple[float, float]) -> float:
    """The bearing (rad, from the centre) ``dt`` s on round the hold, by the midpoint rule: the
    ground speed at the half step's tangent."""
    gs = _tangent_groundspeed(phi + sign * math.pi / 2, airspeed_ms, wind_ms)
    mid = phi + sign * gs * dt / (2 * radius_m)
    gs = _tangent_groundspeed(mid + sign * math.pi / 2, airspeed_ms, wind_ms)
    return phi + sign * max(gs, 0.0) * dt / radius_m


def predict_on_hold(hold: HoldCircle, state: AircraftState, airspeed_ms: float, wind_ms: tuple[float, float],
                    horizon_s: float) -> PredictedPose:
    """The pose ``horizon_s`` vehicle seconds on along ``hold`` from the state's position."""
    frame = LocalFrame(hold.lat_deg, hold.lon_deg)
    x0, y0 = frame.to_local(state.lat_deg, state.lon_deg)
    phi = math.atan2(float(y0), float(x0))
    sign = -1.0 if hold.cw else 1.0
    t = 0.0
    while t < horizon_s:
        dt = min(_STEP_S, horizon_s - t)
        phi = _advance_on_hold(phi, sign, dt, hold.radius_m, airspeed_ms, wind_ms)
        t += dt
    lat, lon = frame.to_geodetic(hold.radius_m * math.cos(phi), hold.radius_m * math.sin(phi))
    heading_math = phi + sign * math.pi / 2
    compass = (90.0 - math.degrees(heading_math)) % 360.0
    return PredictedPose(float(lat), float(lon), state.alt_rel_m, compass, horizon_s, "hold circle",
                         "cw" if hold.cw else "ccw")


def predict(state: AircraftState, hold: Optional[HoldCircle], airspeed_ms: Optional[float],
            wind_ms: tuple[float, float], horizon_s: float) -> PredictedPose:
    """On the hold when there is one (and an air speed), else a constant-curvature arc."""
    if hold is not None and airspeed_ms is not None and airspeed_ms > 1.0:
        return predict_on_hold(hold, state, airspeed_ms, wind_ms, horizon_s)
    return predict_pose(state.lat_deg, state.lon_deg, state.alt_rel_m, state.course_deg, state.groundspeed_ms,
                        state.turn_rate_dps, horizon_s)


#: the re-timed switch must bring the aircraft within this (m) of the plan's start, else it is not re-timed
RETIME_MISS_M = 10.0
#: and moves the moment by at most this (vehicle s)
RETIME_MAX_S = 1.5
_RETIME_STEP_S = 0.05


def _hold_positions(hold: HoldCircle, state: AircraftState, airspeed_ms: float, wind_ms: tuple[float, float],
                    taus: np.ndarray) -> np.ndarray:
    """(n, 2) positions (m, in the hold centre's frame) at the sorted horizons ``taus`` along the hold."""
    frame = LocalFrame(hold.lat_deg, hold.lon_deg)
    x0, y0 = frame.to_local(state.lat_deg, state.lon_deg)
    phi = math.atan2(float(y0), float(x0))
    sign = -1.0 if hold.cw else 1.0
    out = np.empty((taus.size, 2))
    t = 0.0
    for k, tau in enumerate(taus):
        while t < tau - 1e-12:
            dt = min(_STEP_S, tau - t)
            phi = _advance_on_hold(phi, sign, dt, hold.radius_m, airspeed_ms, wind_ms)
            t += dt
        out[k] = hold.radius_m * math.cos(phi), hold.radius_m * math.sin(phi)
    return out


def retime_moment(state: AircraftState, hold: Optional[HoldCircle], airspeed_ms: Optional[float],
                  wind_ms: tuple[float, float], target_lat: float, target_lon: float,
                  moment_vehicle_s: float) -> Optional[float]:
    """The vehicle time (s) near ``moment_vehicle_s`` (within :data:`RETIME_MAX_S`) at which the
    aircraft, predicted from the newest ``state`` on what it flies (as :func:`predict`), passes
    closest to the plan's start (``target_lat``/``target_lon``); None when that pass misses it by
    more than :data:`RETIME_MISS_M` (then the moment stands).

    Why: the moment was chosen seconds ahead, and a prediction that far errs mostly along the track
    (a hold in 8 m/s on ArduPlane SITL: the true airspeed varies 22.9-24.2 m/s round the circle, and
    the aircraft was 6-7 m ahead of the plan's start at the switch). Just before the switch the
    newest state sees the start from a short horizon; switching when the aircraft is there takes the
    along-track error out."""
    h0 = moment_vehicle_s - state.time_s
    lo, hi = max(0.0, h0 - RETIME_MAX_S), h0 + RETIME_MAX_S
    if hi <= 0.0:
        return None
    taus = np.arange(lo, hi + 0.5 * _RETIME_STEP_S, _RETIME_STEP_S)
    if hold is not None and airspeed_ms is not None and airspeed_ms > 1.0:
        frame = LocalFrame(hold.lat_deg, hold.lon_deg)
        xy = _hold_positions(hold, state, airspeed_ms, wind_ms, taus)
    else:
        frame = LocalFrame(state.lat_deg, state.lon_deg)
        pts = [predict_pose(state.lat_deg, state.lon_deg, state.alt_rel_m, state.course_deg, state.groundspeed_ms,
                            state.turn_rate_dps, float(tau)) for tau in taus]
        px, py = frame.to_local(np.array([p.lat_deg for p in pts]), np.array([p.lon_deg for p in pts]))
        xy = np.column_stack([np.asarray(px, float), np.asarray(py, float)])
    tx, ty = frame.to_local(target_lat, target_lon)
    d2 = (xy[:, 0] - float(tx)) ** 2 + (xy[:, 1] - float(ty)) ** 2
    k = int(np.argmin(d2))
    if d2[k] > RETIME_MISS_M ** 2 or k == d2.size - 1 or (k == 0 and lo > 0.0):
        return None  # too far, or the closest pass lies outside the window searched
    tau = float(taus[k])
    if 0 < k < d2.size - 1:  # the vertex of the parabola through the three nearest squared distances
        den = d2[k - 1] - 2.0 * d2[k] + d2[k + 1]
        if den > 0:
            tau += 0.5 * _RETIME_STEP_S * (d2[k - 1] - d2[k + 1]) / den
    return state.time_s + tau


def choose_moment(state: AircraftState, clock: VehicleClock, lead_wall_s: float, *, now_wall_s: float,
                  hold: Optional[HoldCircle], airspeed_ms: Optional[float],
                  wind_ms: tuple[float, float], lead_m: float = 0.0) -> HandoverMoment:
    """The moment ``lead_wall_s`` from ``now_wall_s`` and the predicted pose then (``lead_m`` further on)."""
    wall = now_wall_s + max(lead_wall_s, 0.0)
    vehicle = clock.vehicle_at(wall)
    extra = lead_m / state.groundspeed_ms if state.groundspeed_ms > 1.0 else 0.0
    horizon = max(vehicle - state.time_s, 0.0) + extra
    return HandoverMoment(wall_s=wall, vehicle_s=vehicle + extra,
                          pose=predict(state, hold, airspeed_ms, wind_ms, horizon), lead_wall_s=lead_wall_s)
