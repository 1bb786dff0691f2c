"""Metrics of a flown track against a Plan's continuous path and loiter circle, vectorised.

Frames and units: positions go into the Plan's local frame (x east, y north, metres, the sensor and
circle centre at (0, 0)); times are seconds on the track's clock (``*_t_s``) or seconds since the
mission start (``*_time_s``); angles in degrees unless named ``_rad``.

Phases of a track, in order:

- *before start*: samples before the mission start (found as the first sample within
  max(100 m, 2 rho) of the plan's start point, then the closest one in that approach; or given);
- *transit*: from the start until the loiter capture (or, if it never captures, until it first
  enters the radius band, or the end of the track);
- *loiter*: from capture until the track clearly leaves the circle (| r - R | > max(0.5 R, 5 band)),
  ending at its last sample in the radius band before that, or the end of the track; when it never captures, from its first entry into the
  radius band to the end, and only the samples within that distance of the circle are used for
  direction, radius, turns and altitude;
- *after*: what follows the loiter (e.g. RTL).

Transit cross-track error is the exact distance of each sample to the planned path (straight
segments and arcs, minimum over segments); a sample whose nearest path point is the path's end is
measured against the path *continued by the circle* (the planned flight goes on around it), and
one behind the path's start against the path *preceded by a lead-in* (the start heading's line,
``geometry.LEAD_IN_M`` long): a ground station plans from a pose predicted a little ahead of the
aircraft, so at the mission start it is on that line, behind the first point.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Optional

import numpy as np

from ..errors import InputError
from ..geo import LocalFrame, compass_to_math
from ..mission.plan import Plan
from ..mission.planner import groundspeed_on_track
from .geometry import LEAD_IN_M, TWO_PI, distance_to_path, polar, tangent_heading, wrap_pi
from .track import Track
from .verdict import Thresholds

PHASE_BEFORE, PHASE_TRANSIT, PHASE_LOITER, PHASE_AFTER = 0, 1, 2, 3
MAX_LISTED_GAPS = 20


def _f(v) -> Optional[float]:
    """A float, or None when not finite (JSON has no NaN)."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def planned_capture_time_s(plan: Plan, band_m: float, heading_deg: float) -> float:
    """Seconds from the mission start at which the *planned* flight meets the capture rule (within
    ``band_m`` of the circle and ``heading_deg`` of its tangent, from then on): the event a flown
    capture is timed against. The path ends on the circle with the tangent heading, so this is at
    or a little before the path's end: the band is entered on the last arc or straight. Time along
    the path at the plan's true airspeed in its wind, scaled to ``plan.expected_time_s``."""
    path = plan.path
    L = float(path.length)
    T = float(plan.expected_time_s)
    if L <= 0.0 or T <= 0.0:
        return max(T, 0.0)
    n = int(min(20000, max(200, math.ceil(L / 0.5))))
    s = np.linspace(0.0, L, n + 1)
    poses = path.pose_at(s)
    r, bearing = polar(poses[:, 0], poses[:, 1])
    herr = np.degrees(np.abs(wrap_pi(poses[:, 2] - tangent_heading(bearing, plan.direction))))
    ok = (np.abs(r - float(plan.circle_radius_m)) <= band_m) & (herr <= heading_deg)
    ok[-1] = True  # the path's end is on the circle, tangent (to rounding)
    bad = np.flatnonzero(~ok)
    i = int(bad[-1]) + 1 if bad.size else 0
    mid = 0.5 * (poses[1:, 2] + poses[:-1, 2] + np.where(np.abs(np.diff(poses[:, 2])) > math.pi, TWO_PI, 0.0))
    tas = float(plan.extra.get("true_airspeed_ms") or plan.groundspeed_ms)
    dt = np.diff(s) / groundspeed_on_track(tas, tuple(plan.wind_ms), mid)
    return T * float(np.sum(dt[:i])) / float(np.sum(dt))


def _clean_dict(obj) -> dict:
    d = asdict(obj)
    for k, v in d.items():
        if isinstance(v, float) and not math.isfinite(v):
            d[k] = None
        elif isinstance(v, tuple):
            d[k] = [list(e) if isinstance(e, tuple) else e for e in v]
    return d


@dataclass(frozen=True)
class DataQuality:
    """What the track itself was like. Counts are samples; times in seconds.

    ``n_duplicates``: samples with a timestamp already seen (the first one is kept);
    ``n_out_of_order``: samples recorded with a time earlier than the one before (they are put in
    time order); ``gaps``: (track time of the last sample before the gap, gap length) of each interval
    longer than ``gap_threshold_s`` (the first :data:`MAX_LISTED_GAPS`); ``problems``: human-readable
    findings, including a track that never reaches the loiter.
    """

    n_samples: int
    n_used: int
    n_nonfinite: int
    n_duplicates: int
    n_out_of_order: int
    n_gaps: int
    max_gap_s: float
    gap_threshold_s: float
    gaps: tuple[tuple[float, float], ...]
    median_interval_s: float
    duration_s: float
    start_t_s: float
    start_method: str
    start_offset_m: float
    reader_notes: tuple[str, ...]
    problems: tuple[str, ...]

    def to_dict(self) -> dict:
        return _clean_dict(self)


@dataclass(frozen=True)
class TransitMetrics:
    """Transit (mission start to capture) against the planned path. Metres, seconds, degrees.

    ``worst_*``: where the largest cross-track error happened (track time, since start, lat/lon,
    local x/y). ``progress_m``: furthest arc length reached along the planned path;
    ``alt_error_*``: flown minus planned altitude, the plan interpolated along the path through the
    start altitude and the waypoints' altitudes.
    """

    n_points: int
    xtrack_mean_m: float
    xtrack_rms_m: float
    xtrack_p95_m: float
    xtrack_max_m: float
    worst_t_s: float
    worst_time_s: float
    worst_lat: float
    worst_lon: float
    worst_x_m: float
    worst_y_m: float
    progress_m: float
    progress_fraction: float
    planned_length_m: float
    flown_length_m: float
    duration_s: float
    alt_error_mean_m: float
    alt_error_rms_m: float
    alt_error_max_m: float

    def to_dict(self) -> dict:
        return _clean_dict(self)


@dataclass(frozen=True)
class LoiterMetrics:
    """Arrival on and flight around the circle. Metres, seconds, degrees.

    ``reached_circle``: entered the radius band at all; ``captured``: held the band and the tangent
    course for the hold time. ``capture_time_s`` counts from the mission start;
    ``expected_time_s`` is the plan's time to the path's end and ``planned_capture_time_s`` the
    time its own flight meets the same capture rule (:func:`planned_capture_time_s`, a little
    earlier); ``time_ratio`` is the flown capture time over the planned one. ``direction`` is from
    the sign of the angular rate about the centre over the loiter phase (the phase after first
    entering the band when never captured);
    ``angular_rate_deg_s`` is signed (+ counter-clockwise). Radius statistics and ``turns_completed``
    (in the planned direction, negative when circling the other way) cover the loiter phase;
    ``n_points`` and ``duration_s`` count its samples near the circle.
    """

    reached_circle: bool
    reached_t_s: Optional[float]
    captured: bool
    capture_t_s: Optional[float]
    capture_time_s: Optional[float]
    expected_time_s: float
    planned_capture_time_s: float
    time_ratio: Optional[float]
    capture_lat: Optional[float]
    capture_lon: Optional[float]
    capture_x_m: Optional[float]
    capture_y_m: Optional[float]
    n_points: int
    duration_s: float
    direction: Optional[str]
    planned_direction: str
    angular_rate_deg_s: Optional[float]
    radius_mean_m: Optional[float]
    radius_std_m: Optional[float]
    radius_min_m: Optional[float]
    radius_max_m: Optional[float]
    planned_radius_m: float
    radius_error_m: Optional[float]
    radius_rms_error_m: Optional[float]
    turns_completed: Optional[float]
    planned_turns: float
    groundspeed_mean_ms: Optional[float]
    alt_mean_m: Optional[float]
    alt_error_mean_m: Optional[float]
    alt_error_rms_m: Optional[float]
    alt_error_max_m: Optional[float]
    left_t_s: Optional[float]

    def to_dict(self) -> dict:
        return _clean_dict(self)


@dataclass(frozen=True, eq=False)
class TrackSeries:
    """Per-sample arrays of the cleaned (time-ordered, de-duplicated) track, for plots.

    ``error_m``: cross-track error to the path (transit, before start) or | r - R | (loiter, after);
    ``phase``: 0 before start, 1 transit, 2 loiter, 3 after.
    """

    t_s: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    alt_m: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    error_m: np.ndarray
    phase: np.ndarray


@dataclass(frozen=True, eq=False)
class Metrics:
    """All measurements of one track against one plan (``series`` is not serialised)."""

    quality: DataQuality
    transit: TransitMetrics
    loiter: LoiterMetrics
    series: TrackSeries

    def to_dict(self) -> dict:
        return {"quality": self.quality.to_dict(), "transit": self.transit.to_dict(), "loiter": self.loiter.to_dict()}


def _runs(mask: np.ndarray, breaks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (inclusive) indices of runs of True in ``mask``; ``breaks[i]`` splits before i."""
    m = mask.astype(bool)
    if not m.any():
        return np.empty(0, int), np.empty(0, int)
    prev = np.concatenate([[False], m[:-1]]) & ~breaks
    nxt = np.concatenate([m[1:] & ~breaks[1:], [False]])
    starts = np.flatnonzero(m & ~prev)
    ends = np.flatnonzero(m & ~nxt)
    return starts, ends


def _derived_course(t: np.ndarray, x: np.ndarray, y: np.ndarray, dt_med: float) -> tuple[np.ndarray, np.ndarray]:
    """Course (math rad) and ground speed (m/s) from positions, differenced over about +-1 s."""
    n = t.size
    k = int(max(1, round(1.0 / dt_med))) if dt_med > 0 else 1
    i = np.arange(n)
    a = np.clip(i - k, 0, n - 1)
    b = np.clip(i + k, 0, n - 1)
    dx, dy, dtt = x[b] - x[a], y[b] - y[a], t[b] - t[a]
    course = np.arctan2(dy, dx)
    with np.errstate(invalid="ignore", divide="ignore"):
        gs = np.where(dtt > 0, np.hypot(dx, dy) / dtt, np.nan)
    return course, gs


def _alt_profile(plan: Plan, frame: LocalFrame) -> tuple[np.ndarray, np.ndarray]:
    """Planned altitude (m above home) against arc length (m) along the path."""
    s_pts = [0.0]
    a_pts = [float(plan.start_alt_m)]
    wp = np.asarray(plan.waypoints, dtype=float).reshape(-1, 3)
    if wp.shape[0]:
        wx, wy = frame.to_local(wp[:, 0], wp[:, 1])
        _, ws = distance_to_path(plan.path, np.asarray(wx, float), np.asarray(wy, float))
        order = np.argsort(ws, kind="stable")
        s_pts += list(ws[order])
        a_pts += list(wp[order, 2])
    L = plan.path.length
    s_pts.append(max(L, s_pts[-1]))
    a_pts.append(float(plan.loiter_alt_m))
    return np.asarray(s_pts), np.asarray(a_pts)


def _stats(e: np.ndarray) -> tuple[float, float, float]:
    if e.size == 0:
        return math.nan, math.nan, math.nan
    i = int(np.argmax(np.abs(e)))
    return float(np.mean(e)), float(np.sqrt(np.mean(e * e))), float(e[i])


def compute_metrics(plan: Plan, track: Track, limits: Thresholds, start_time_s: Optional[float] = None) -> Metrics:
    """Measure ``track`` against ``plan`` with resolved ``limits`` (see :meth:`Thresholds.resolve`).

    ``start_time_s`` (track clock) fixes the mission start; by default it is found from the plan's
    start point (module docstring). Raises :class:`InputError` for fewer than two usable samples.
    """
    src = track.source or "track"
    n_raw = len(track)
    finite = np.isfinite(track.t_s) & np.isfinite(track.lat) & np.isfinite(track.lon) & np.isfinite(track.alt_m)
    n_nonfinite = int(n_raw - finite.sum())
    idx_f = np.flatnonzero(finite)
    t_raw = track.t_s[idx_f]
    n_ooo = int(np.count_nonzero(np.diff(t_raw) < 0)) if t_raw.size > 1 else 0
    order = idx_f[np.argsort(t_raw, kind="stable")]
    ts = track.t_s[order]
    keep = np.concatenate([[True], np.diff(ts) > 0]) if ts.size else np.zeros(0, bool)
    n_dup = int(ts.size - keep.sum())
    sel = order[keep]
    if sel.size < 2:
        raise InputError(f"{src}: {sel.size} usable sample(s) (of {n_raw}); need at least 2 to check a flight")
    t = track.t_s[sel]
    lat, lon, alt = track.lat[sel], track.lon[sel], track.alt_m[sel]
    n = t.size

    frame = LocalFrame(plan.origin_lat, plan.origin_lon)
    x, y = frame.to_local(lat, lon)
    x = np.asarray(x, float)
    y = np.asarray(y, float)

    dt = np.diff(t)
    dt_med = float(np.median(dt))
    gap_thr = max(1.0, 5.0 * dt_med)
    gap_idx = np.flatnonzero(dt > gap_thr)
    gaps = tuple((float(t[i]), float(dt[i])) for i in gap_idx[:MAX_LISTED_GAPS])
    max_gap = float(dt.max())
    breaks = np.concatenate([[False], dt > gap_thr])

    course_d, gs_d = _derived_course(t, x, y, dt_med)
    course = course_d
    if track.heading_deg is not None:
        h = track.heading_deg[sel]
        course = np.where(np.isfinite(h), compass_to_math(np.nan_to_num(h)), course_d)
    gs = gs_d
    if track.groundspeed_ms is not None:
        g = track.groundspeed_ms[sel]
        gs = np.where(np.isfinite(g), g, gs_d)

    # mission start
    sx, sy, _ = plan.path.start
    d_start = np.hypot(x - sx, y - sy)
    start_tol = max(100.0, 2.0 * plan.turn_radius_m)
    problems: list[str] = []
    if start_time_s is not None:
        i0 = int(min(np.searchsorted(t, float(start_time_s)), n - 1))
        method = "given"
    elif d_start[0] <= start_tol:
        i0, method = 0, "first sample"
    else:
        near = d_start <= start_tol
        if near.any():
            a = int(np.argmax(near))
            rs, re_ = _runs(near, np.zeros(n, bool))
            b = int(re_[0]) + 1
            i0 = a + int(np.argmin(d_start[a:b]))
            method = f"closest approach to the plan start (within {start_tol:g} m)"
        else:
            i0, method = 0, "track start"
            problems.append(f"the track never comes within {start_tol:g} m of the plan start "
                            f"(closest {d_start.min():.0f} m); measured from its first sample")
    t0 = float(t[i0])

    # loiter capture
    R = float(plan.circle_radius_m)
    r, bearing = polar(x, y)
    after_start = np.arange(n) >= i0
    band = (np.abs(r - R) <= limits.capture_band_m) & after_start
    herr = np.degrees(np.abs(wrap_pi(course - tangent_heading(bearing, plan.direction))))
    ok = band & (herr <= limits.capture_heading_deg)
    starts, ends = _runs(ok, breaks)
    held = np.flatnonzero(t[ends] - t[starts] >= limits.capture_hold_s) if starts.size else np.empty(0, int)
    captured = held.size > 0
    i_cap = int(starts[held[0]]) if captured else None
    reached = bool(band.any())
    i_reach = int(np.argmax(band)) if reached else None
    i_loit = i_cap if captured else i_reach
    exit_tol = max(0.5 * R, 5.0 * limits.capture_band_m)
    if captured:
        away = np.flatnonzero(np.abs(r[i_loit:] - R) > exit_tol)
        if away.size:
            # it left: the loiter ends at its last sample in the band before that
            j = i_loit + int(away[0])
            in_band = np.flatnonzero(np.abs(r[i_loit:j] - R) <= limits.capture_band_m)
            i_end = i_loit + int(in_band[-1]) + 1
        else:
            i_end = n
    else:
        i_end = n  # not established: look at everything it did near the circle from then on
    i_tr_end = i_loit if i_loit is not None else n

    phase = np.full(n, PHASE_BEFORE, dtype=np.int8)
    phase[i0:i_tr_end] = PHASE_TRANSIT
    if i_loit is not None:
        phase[i_loit:i_end] = PHASE_LOITER
        phase[i_end:] = PHASE_AFTER

    # cross-track error against the path continued by the circle
    L = plan.path.length
    d_path, s_along = distance_to_path(plan.path, x, y, lead_in_m=LEAD_IN_M)
    at_end = s_along >= L - 1e-6
    xt = np.where(at_end, np.minimum(d_path, np.abs(r - R)), d_path)
    error = np.where(phase >= PHASE_LOITER, np.abs(r - R), xt)

    sl = slice(i0, i_tr_end)
    e = xt[sl]
    s_al, a_pts = _alt_profile(plan, frame)
    if e.size:
        w = i0 + int(np.argmax(e))
        seg_len = float(np.sum(np.hypot(np.diff(x[sl]), np.diff(y[sl])))) if e.size > 1 else 0.0
        ae = alt[sl] - np.interp(s_along[sl], s_al, a_pts)
        am, ar, ax = _stats(ae)
        transit = TransitMetrics(
            n_points=int(e.size), xtrack_mean_m=float(e.mean()), xtrack_rms_m=float(np.sqrt(np.mean(e * e))),
            xtrack_p95_m=float(np.percentile(e, 95)), xtrack_max_m=float(e.max()),
            worst_t_s=float(t[w]), worst_time_s=float(t[w] - t0), worst_lat=float(lat[w]), worst_lon=float(lon[w]),
            worst_x_m=float(x[w]), worst_y_m=float(y[w]),
            progress_m=float(s_along[sl].max()), progress_fraction=float(s_along[sl].max() / L) if L > 0 else 1.0,
            planned_length_m=float(L), flown_length_m=seg_len, duration_s=float(t[i_tr_end - 1] - t0),
            alt_error_mean_m=am, alt_error_rms_m=ar, alt_error_max_m=ax,
        )
    else:
        nan = math.nan
        transit = TransitMetrics(0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                                 float(L) if captured else 0.0, 1.0 if captured else 0.0, float(L), 0.0, 0.0,
                                 nan, nan, nan)

    # loiter phase
    exp_t = float(plan.expected_time_s)
    cap_t = planned_capture_time_s(plan, limits.capture_band_m, limits.capture_heading_deg)
    lsl = slice(i_loit, i_end) if i_loit is not None else slice(0, 0)
    # samples of the phase near the circle (all of them once captured: the phase ends on leaving)
    near = np.abs(r[lsl] - R) <= exit_tol
    rl = r[lsl][near]
    nl = int(rl.size)
    direction = rate = turns = None
    rmean = rstd = rmin = rmax = rerr = rrms = gsm = altm = aem = aer = aex = None
    if nl >= 2:
        # angular rate about the centre, summed over consecutive samples both near the circle
        dphi = wrap_pi(np.diff(bearing[lsl]))
        both = near[1:] & near[:-1]
        delta = float(np.sum(dphi[both]))
        dur = float(np.sum(np.diff(t[lsl])[both]))
        rate = math.degrees(delta / dur) if dur > 0 else None
        if delta != 0.0:
            direction = "ccw" if delta > 0 else "cw"
        turns = delta / TWO_PI * (1.0 if plan.direction == "ccw" else -1.0)
        rmean, rstd = float(rl.mean()), float(rl.std())
        rmin, rmax = float(rl.min()), float(rl.max())
        rerr = rmean - R
        rrms = float(np.sqrt(np.mean((rl - R) ** 2)))
        gl = gs[lsl][near]
        gsm = _f(np.nanmean(gl)) if np.isfinite(gl).any() else None
        al = alt[lsl][near]
        altm = float(al.mean())
        aem, aer, aex = _stats(al - float(plan.loiter_alt_m))
    loiter = LoiterMetrics(
        reached_circle=reached, reached_t_s=_f(t[i_reach]) if reached else None,
        captured=captured, capture_t_s=_f(t[i_cap]) if captured else None,
        capture_time_s=_f(t[i_cap] - t0) if captured else None, expected_time_s=exp_t,
        planned_capture_time_s=cap_t,
        time_ratio=_f((t[i_cap] - t0) / cap_t) if captured and cap_t > 0 else None,
        capture_lat=_f(lat[i_cap]) if captured else None, capture_lon=_f(lon[i_cap]) if captured else None,
        capture_x_m=_f(x[i_cap]) if captured else None, capture_y_m=_f(y[i_cap]) if captured else None,
        n_points=nl, duration_s=float(np.sum(np.diff(t[lsl])[near[1:] & near[:-1]])) if nl >= 2 else 0.0,
        direction=direction, planned_direction=plan.direction, angular_rate_deg_s=_f(rate),
        radius_mean_m=rmean, radius_std_m=rstd, radius_min_m=rmin, radius_max_m=rmax, planned_radius_m=R,
        radius_error_m=rerr, radius_rms_error_m=rrms, turns_completed=_f(turns), planned_turns=float(plan.turns),
        groundspeed_mean_ms=gsm, alt_mean_m=altm, alt_error_mean_m=_f(aem), alt_error_rms_m=_f(aer),
        alt_error_max_m=_f(aex), left_t_s=_f(t[i_end]) if (i_loit is not None and i_end < n) else None,
    )

    if n_nonfinite:
        problems.append(f"{n_nonfinite} sample(s) with missing or non-finite values were dropped")
    if n_dup:
        problems.append(f"{n_dup} duplicate timestamp(s) (the first sample of each time kept)")
    if n_ooo:
        problems.append(f"{n_ooo} sample(s) out of time order (sorted)")
    if gap_idx.size:
        problems.append(f"{gap_idx.size} gap(s) longer than {gap_thr:g} s, the longest {max_gap:.1f} s "
                        f"at t={t[int(np.argmax(dt))]:.1f} s")
    if not reached:
        problems.append("the track never reaches the loiter circle "
                        f"(closest |r - R| {np.min(np.abs(r[i0:] - R)):.0f} m)")
    elif not captured:
        problems.append("the track reaches the circle but never captures it (course or radius not held)")
    quality = DataQuality(
        n_samples=n_raw, n_used=n, n_nonfinite=n_nonfinite, n_duplicates=n_dup, n_out_of_order=n_ooo,
        n_gaps=int(gap_idx.size), max_gap_s=max_gap, gap_threshold_s=gap_thr, gaps=gaps,
        median_interval_s=dt_med, duration_s=float(t[-1] - t[0]), start_t_s=t0, start_method=method,
        start_offset_m=float(d_start[i0]), reader_notes=tuple(track.notes), problems=tuple(problems),
    )
    for a in (t, lat, lon, alt, x, y, error, phase):
        a.setflags(write=False)
    series = TrackSeries(t, lat, lon, alt, x, y, error, phase)
    return Metrics(quality, transit, loiter, series)
