"""Check a flown track against a tour: every loiter captured in order, in its direction, with its
turns, and the cross-track of every leg; a plot of them all.

Frames and units: the tour's local frame (x east, y north, m), times s on the track's clock,
angles deg. Per visit k, searched in order after the previous visit ended:

- *capture*: the first sample from which the track stays within ``band`` of circle k (|d - r|)
  with its course within 20 deg of the planned tangent for ``hold_s`` (the single-sensor rule;
  one sample for a 0-turn pass); where the track has no course, the course between samples;
- *exit*: the last sample still on the circle (in the band, along the tangent) and nearer to it
  than to the next planned leg; ``exit_late_deg`` is its angle past the planned departure;
- *loiter*: from capture until the track clearly leaves (|d - r| > max(0.5 r, 5 band)); the
  turns flown are the swept angle / 2 pi (signed by the planned direction), the direction the
  sign of the swept angle, the radius the mean distance to the centre;
- *leg k*: the samples from the end of visit k-1 (the start for k = 0) to capture k, against the
  planned leg (exact distance to its straights and arcs); RMS and max.

Passes when every visit is captured, in order, flown in its planned direction, with at least its
turns minus 0.1 (ArduPlane counts turns only once on the circle), and every leg's cross-track is
within the single-sensor limits (RMS max(10 m, 0.2 rho), max max(25 m, 0.5 rho)).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..atomic import write_text_atomic
from .geometry import distance_to_path
from .track import Track

TURNS_SLACK = 0.1
CAPTURE_HEADING_DEG = 20.0
CAPTURE_HOLD_S = 5.0


@dataclass(frozen=True)
class VisitCheck:
    """One visit: ``sensor`` (1-based), planned/flown direction, turns planned/flown, radius
    planned/flown (m), capture time (s from the track start or None), exit angle error (deg, flown
    minus planned departure along the circulation; None if not captured)."""

    visit: int
    sensor: int
    captured: bool
    direction_planned: str
    direction_flown: Optional[str]
    turns_planned: float
    turns_flown: Optional[float]
    radius_planned_m: float
    radius_flown_m: Optional[float]
    capture_time_s: Optional[float]
    exit_late_deg: Optional[float]


@dataclass(frozen=True)
class LegCheck:
    """One leg: cross-track RMS and max (m) over its samples, and their count."""

    leg: int
    rms_m: Optional[float]
    max_m: Optional[float]
    samples: int


@dataclass(frozen=True)
class TourReport:
    passed: bool
    visits: tuple[VisitCheck, ...]
    legs: tuple[LegCheck, ...]
    failures: tuple[str, ...]
    limits: dict

    def to_dict(self) -> dict:
        return {"passed": self.passed, "visits": [asdict(v) for v in self.visits],
                "legs": [asdict(leg) for leg in self.legs], "failures": list(self.failures), "limits": self.limits}

    def summary_text(self) -> str:
        lines = []
        for v in self.visits:
            if not v.captured:
                lines.append(f"visit {v.visit} (sensor {v.sensor}): NOT captured")
                continue
            lines.append(f"visit {v.visit} (sensor {v.sensor}): {v.direction_flown} (planned {v.direction_planned}), "
                         f"{v.turns_flown:.2f} turns (planned {v.turns_planned:g}), radius {v.radius_flown_m:.1f} m "
                         f"(planned {v.radius_planned_m:.1f}), exit {v.exit_late_deg:+.0f} deg")
        for leg in self.legs:
            if leg.samples:
                lines.append(f"leg {leg.leg}: cross-track RMS {leg.rms_m:.1f} m, max {leg.max_m:.1f} m")
        lines.append("verdict: " + ("PASSED" if self.passed else "FAILED: " + "; ".join(self.failures)))
        return "\n".join(lines)


def _course(t, x, y, heading_deg):
    if heading_deg is not None and np.isfinite(heading_deg).all():
        return np.radians(90.0 - heading_deg)  # compass -> math
    dx = np.gradient(x, t)
    dy = np.gradient(y, t)
    return np.arctan2(dy, dx)


def _start_index(tour, x, y, t, start_time_s):
    """The mission start: the sample at ``start_time_s``, else the closest one to the tour's start
    in the last approach within max(100 m, 2 rho) of it before the track first reaches the first
    loiter's circle (a takeoff can pass the start point earlier), else 0."""
    if start_time_s is not None:
        return int(np.searchsorted(t, start_time_s))
    x0, y0, _ = tour.extra["start_local"]
    d = np.hypot(x - x0, y - y0)
    near = d <= max(100.0, 2.0 * tour.turn_radius_m)
    s = tour.sensors[tour.order[0]]
    cx, cy = (float(v) for v in tour.local_frame().to_local(s.lat, s.lon))
    on_first = np.flatnonzero(np.abs(np.hypot(x - cx, y - cy) - tour.circle_radius_m[0]) <= 0.1 * tour.circle_radius_m[0])
    limit = int(on_first[0]) if on_first.size else d.size
    idx = np.flatnonzero(near[:limit])
    if not idx.size:
        return 0
    j = int(idx[-1]) + 1  # the end of the last approach before the first loiter
    gaps = np.flatnonzero(~near[:j])
    i = int(gaps[-1]) + 1 if gaps.size else 0
    return i + int(np.argmin(d[i:j]))


def check_tour(tour, track: Track, start_time_s: Optional[float] = None) -> TourReport:
    """Check ``track`` against ``tour`` (a :class:`~loiterpath.mission.tour_plan.TourPlan`) from
    the mission start (``start_time_s`` on the track's clock, or found near the tour's start)."""
    frame = tour.local_frame()
    ok = np.isfinite(track.t_s) & np.isfinite(track.lat) & np.isfinite(track.lon)
    t = track.t_s[ok]
    x, y = frame.to_local(track.lat[ok], track.lon[ok])
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    hd = track.heading_deg[ok] if track.heading_deg is not None else None
    first = _start_index(tour, x, y, t, start_time_s)
    t, x, y = t[first:], x[first:], y[first:]
    hd = hd[first:] if hd is not None else None
    course = _course(t, x, y, hd)
    rho = tour.turn_radius_m
    rms_lim, max_lim = max(10.0, 0.2 * rho), max(25.0, 0.5 * rho)
    visits, legs, failures = [], [], []
    i0 = 0
    leg_start = 0
    for k, idx in enumerate(tour.order):
        s = tour.sensors[idx]
        cx, cy = (float(v) for v in frame.to_local(s.lat, s.lon))
        R = tour.circle_radius_m[k]
        band = max(2.0, 0.08 * R) + 0.1 * R  # the single-sensor band, widened for the flown/commanded gap
        sg = 1.0 if tour.directions[k] == "ccw" else -1.0
        d = np.hypot(x - cx, y - cy)
        ang = np.arctan2(y - cy, x - cx)
        tangent = ang + sg * 0.5 * math.pi
        good = (np.abs(d - R) <= band) & (np.cos(course - tangent) >= math.cos(math.radians(CAPTURE_HEADING_DEG)))
        cap = None
        j = i0
        # a 0-turn visit is a tangential pass: one sample on the circle along the tangent is enough
        hold = CAPTURE_HOLD_S if s.turns > 0 else 0.0
        while j < t.size:
            if good[j]:
                end = max(int(np.searchsorted(t, t[j] + hold)), j + 1)
                if end <= t.size and good[j:end].all():
                    cap = j
                    break
                bad = np.flatnonzero(~good[j:end])
                j += int(bad[0]) + 1 if bad.size else 1
            else:
                j += 1
        if cap is None:
            visits.append(VisitCheck(k + 1, idx + 1, False, tour.directions[k], None, tour.sensors[idx].turns, None,
                                     R, None, None, None))
            failures.append(f"visit {k + 1} (sensor {idx + 1}) not captured")
            break
        far = max(0.5 * R, 5.0 * band)
        out = np.flatnonzero(np.abs(d[cap:] - R) > far)
        stop = cap + (int(out[0]) if out.size else t.size - cap)
        # the exit: the last sample nearer the circle than the next leg (the tangent band alone
        # would run on along a next leg that turns tighter the same way)
        if k + 1 < len(tour.legs):
            e_next, _ = distance_to_path(tour.legs[k + 1], x[cap:stop], y[cap:stop])
            on = np.flatnonzero((np.abs(d[cap:stop] - R) <= e_next) & good[cap:stop])
        else:
            on = np.flatnonzero(good[cap:stop])
        ex = cap + int(on[-1]) if on.size else cap
        sweep = np.unwrap(ang[cap:ex + 1])
        swept = float(sweep[-1] - sweep[0])
        # direction from the course against the radius (also for a short 0-turn pass)
        flown_dir = "ccw" if float(np.mean(np.sin(course[cap:ex + 1] - ang[cap:ex + 1]))) > 0 else "cw"
        turns = abs(swept) / (2.0 * math.pi)
        late = math.degrees(((sg * (ang[ex] - tour.departure_rad[k])) + math.pi) % (2 * math.pi) - math.pi)
        last = k == len(tour.order) - 1
        if last and tour.end == "hold":
            late = 0.0
        visits.append(VisitCheck(k + 1, idx + 1, True, tour.directions[k], flown_dir, s.turns, turns, R,
                                 float(np.mean(d[cap:ex + 1])), float(t[cap] - t[0]), late))
        if flown_dir != tour.directions[k]:
            failures.append(f"visit {k + 1} flown {flown_dir}, planned {tour.directions[k]}")
        need = s.turns - TURNS_SLACK if not (last and tour.end == "hold") else min(s.turns, 1.0) - TURNS_SLACK
        if turns < need:
            failures.append(f"visit {k + 1}: {turns:.2f} turns flown, {s.turns:g} planned")
        legs.append(_leg(k, _leg_error(tour.legs[k], x[leg_start:cap], y[leg_start:cap], d[leg_start:cap], R)))
        i0 = ex + 1
        leg_start = ex + 1
    if tour.end == "return" and len(visits) == len(tour.order) and visits[-1].captured:
        e, _ = distance_to_path(tour.legs[-1], x[leg_start:], y[leg_start:])
        rr = tour.return_to[2]
        rx, ry = frame.to_local(tour.return_to[0], tour.return_to[1])
        e = e[np.hypot(x[leg_start:] - rx, y[leg_start:] - ry) > rr * 1.3]  # until the return circle
        legs.append(_leg(len(tour.order), e))
    for leg in legs:
        if leg.samples and (leg.rms_m > rms_lim or leg.max_m > max_lim):
            failures.append(f"leg {leg.leg}: cross-track RMS {leg.rms_m:.1f} m / max {leg.max_m:.1f} m "
                            f"(limits {rms_lim:.0f} / {max_lim:.0f} m)")
    return TourReport(passed=not failures, visits=tuple(visits), legs=tuple(legs), failures=tuple(failures),
                      limits={"transit_rms_m": rms_lim, "transit_max_m": max_lim, "turns_slack": TURNS_SLACK})


def _leg_error(path, x: np.ndarray, y: np.ndarray, d_centre: np.ndarray, radius_m: float) -> np.ndarray:
    """Cross-track (m) against the leg continued by its loiter circle, as the single-sensor checker
    measures a transit: past the leg's end the aircraft flies on round the circle, and until it
    holds the tangent (capture) the distance to the leg's end point alone would count that as error
    (ArduPlane SITL: 30 m on a leg whose aircraft was 2-11 m off the circle after a reversal)."""
    e, along = distance_to_path(path, x, y)
    at_end = along >= path.length - 1e-6
    return np.where(at_end, np.minimum(e, np.abs(d_centre - radius_m)), e)


def _leg(k: int, e: np.ndarray) -> LegCheck:
    if not e.size:
        return LegCheck(k, None, None, 0)
    return LegCheck(k, float(np.sqrt(np.mean(e * e))), float(np.max(e)), int(e.size))


def write_tour_report(report: TourReport, path) -> Path:
    return write_text_atomic(path, json.dumps(report.to_dict(), indent=2) + "\n")


def plot_tour(tour, track: Track, report: TourReport, path: str | os.PathLike, dpi: int = 110) -> Path:
    """The planned legs and loiters, the flown track, each visit's capture marked; a PNG."""
    import io

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..atomic import write_bytes_atomic

    frame = tour.local_frame()
    fig, ax = plt.subplots(figsize=(9, 9))
    for k, p in enumerate(tour.legs):
        pts = p.sample(10.0)
        ax.plot(pts[:, 0], pts[:, 1], color="tab:blue", lw=1.0, label="planned" if k == 0 else None)
    a = np.linspace(0, 2 * math.pi, 145)
    for k, idx in enumerate(tour.order):
        s = tour.sensors[idx]
        cx, cy = frame.to_local(s.lat, s.lon)
        R = tour.circle_radius_m[k]
        ax.plot(cx + R * np.cos(a), cy + R * np.sin(a), color="tab:orange", lw=1.0)
        v = report.visits[k] if k < len(report.visits) else None
        tag = "missed" if v is None or not v.captured else f"{v.direction_flown} {v.turns_flown:.1f}"
        ax.annotate(f"{k + 1}: {tag}", (cx, cy), ha="center", fontsize=8)
    x, y = track.to_local(frame)
    ax.plot(x, y, color="k", lw=0.7, alpha=0.7, label="flown")
    ax.set_aspect("equal")
    ax.legend(loc="best")
    ax.set_title(("PASSED" if report.passed else "FAILED") + f": tour of {len(tour.order)} sensors")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return write_bytes_atomic(path, buf.getvalue())
