"""A PNG of a check: planned path, waypoints and circle, the flown track coloured by its error.

Needs matplotlib (the optional extra: ``pip install 'loiterpath[plot]'``); imported only here and
only when drawing. Uses the Agg canvas directly (no display, no pyplot global state). Axes are
metres in the Plan's local frame (x east, y north, the sensor at (0, 0)), equal aspect.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..atomic import write_bytes_atomic
from ..errors import InputError
from ..files.route_png import heading_marker
from ..geo import LocalFrame
from ..mission.plan import Plan
from .metrics import PHASE_BEFORE, PHASE_LOITER, PHASE_TRANSIT
from .report import Report
from .track import Track

INSTALL_HINT = "plotting needs matplotlib: pip install 'loiterpath[plot]'"


def require_matplotlib():
    """Import matplotlib or raise :class:`InputError` saying how to enable plotting."""
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    return matplotlib


def plot_report(plan: Plan, track: Track, report: Report, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Draw ``report`` (from ``check_track(plan, track)``) to a PNG at ``path``, written atomically.

    Shows the planned path (continuous), its waypoints, the planned circle, the mission start, the
    flown track coloured by cross-track error (| r - R | once loitering), the worst transit point
    and the capture point. ``track`` is unused beyond the report's cleaned series (kept for the API).
    """
    require_matplotlib()
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    m = report.metrics
    s = m.series
    fig = Figure(figsize=(14.0, 6.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax_all = fig.add_subplot(1, 2, 1)
    ax_zoom = fig.add_subplot(1, 2, 2)
    pts = plan.path.sample(max(plan.path.length / 2000.0, 0.5)) if plan.path.length > 0 else \
        np.asarray([plan.path.start])
    R = plan.circle_radius_m
    wp = np.asarray(plan.waypoints, dtype=float).reshape(-1, 3)
    frame = LocalFrame(plan.origin_lat, plan.origin_lon)
    wx, wy = frame.to_local(wp[:, 0], wp[:, 1]) if wp.shape[0] else (np.empty(0), np.empty(0))
    before = s.phase == PHASE_BEFORE
    flown = ~before
    xy = np.column_stack([s.x_m, s.y_m])
    both = flown[1:] & flown[:-1]
    seg = np.stack([xy[:-1], xy[1:]], axis=1)[both]
    err = 0.5 * (s.error_m[:-1] + s.error_m[1:])[both]
    vmax = max(float(np.percentile(err, 99)) if err.size else 1.0, 1.0)
    tr, lo = m.transit, m.loiter
    lc = None
    for ax in (ax_all, ax_zoom):
        ax.plot(pts[:, 0], pts[:, 1], "--", color="black", lw=1.3,
                label=f"planned path ({plan.path.word or '-'}, {plan.path.length:.0f} m)", zorder=3)
        a = np.linspace(0, 2 * math.pi, 361)
        ax.plot(R * np.cos(a), R * np.sin(a), ":", color="tab:blue", lw=1.5,
                label=f"planned circle R {R:.0f} m ({plan.direction})", zorder=5)
        k = 1.0 if plan.direction == "ccw" else -1.0
        ax.annotate("", xy=(-k * 0.3 * R, R * 1.06), xytext=(k * 0.3 * R, R * 1.06),
                    arrowprops=dict(arrowstyle="->", color="tab:blue", lw=1.5), zorder=5)
        if wp.shape[0]:
            ax.plot(wx, wy, "s", mfc="white", mec="black", ms=6, label="waypoints", zorder=6)
        sx, sy, sth = plan.path.start
        ax.plot([sx], [sy], marker=heading_marker(sth), color="black", ms=13, ls="none",
                label="plan start", zorder=6)
        ax.plot([0], [0], "+", color="tab:blue", ms=12, mew=2, label="sensor (circle centre)", zorder=6)
        if before.any():
            ax.plot(s.x_m[before], s.y_m[before], color="0.7", lw=1.0, label="track before start", zorder=2)
        if seg.shape[0]:
            lc = LineCollection(seg, cmap="plasma", linewidths=2.2, zorder=4, label="flown track")
            lc.set_array(err)
            lc.set_clim(0.0, vmax)
            ax.add_collection(lc)
        if tr.n_points:
            ax.plot([tr.worst_x_m], [tr.worst_y_m], "o", mfc="none", mec="red", ms=12, mew=2,
                    label=f"worst transit error {tr.xtrack_max_m:.1f} m", zorder=7)
        if lo.captured:
            ax.plot([lo.capture_x_m], [lo.capture_y_m], "*", color="limegreen", mec="black", ms=17,
                    label=f"capture at {lo.capture_time_s:.1f} s (plan {lo.planned_capture_time_s:.1f} s)", zorder=8)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, color="0.9")
        ax.set_xlabel("east of the sensor (m)")
        ax.set_ylabel("north of the sensor (m)")
    xs = np.concatenate([pts[:, 0], s.x_m[flown], [-R, R]])
    ys = np.concatenate([pts[:, 1], s.y_m[flown], [-R, R]])
    span = max(xs.max() - xs.min(), ys.max() - ys.min(), 1.0)
    cx, cy = 0.5 * (xs.max() + xs.min()), 0.5 * (ys.max() + ys.min())
    h = 0.53 * span
    ax_all.set_xlim(cx - h, cx + h)
    ax_all.set_ylim(cy - h, cy + h)
    # the close-up: the circle, and the worst transit point when it is near (within 4 R)
    z = 2.0 * R
    if tr.n_points and math.hypot(tr.worst_x_m, tr.worst_y_m) <= 4.0 * R:
        z = max(z, 1.15 * max(abs(tr.worst_x_m), abs(tr.worst_y_m)))
    ax_zoom.set_xlim(-z, z)
    ax_zoom.set_ylim(-z, z)
    ax_all.set_title("whole flight", fontsize=10)
    ax_zoom.set_title("arrival and loiter", fontsize=10)
    ax_all.legend(loc="best", fontsize=8, framealpha=0.85)
    if lc is not None:
        cb = fig.colorbar(lc, ax=[ax_all, ax_zoom], shrink=0.85, pad=0.02)
        cb.set_label("flown track: cross-track error, | r - R | on the circle (m)")
    verdict = "PASS" if report.passed else "FAIL: " + ", ".join(report.failed)
    sub = (f"transit RMS {tr.xtrack_rms_m:.1f} m, max {tr.xtrack_max_m:.1f} m" if tr.n_points else "no transit") + \
        (f"; loiter {lo.direction}, R {lo.radius_mean_m:.1f} +- {lo.radius_std_m:.1f} m, {lo.turns_completed:.1f} turns"
         if lo.radius_mean_m is not None else "")
    fig.suptitle(f"{Path(str(report.track_source)).name}: {verdict}\n{sub}", fontsize=11)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return write_bytes_atomic(path, buf.getvalue())


__all__ = ["INSTALL_HINT", "plot_report", "require_matplotlib", "PHASE_TRANSIT", "PHASE_LOITER"]
