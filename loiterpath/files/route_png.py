"""A PNG picture of a planned route: path, turn circles, waypoints/loiter items, target circle.

Needs matplotlib (the optional extra ``pip install 'loiterpath[plot]'``), imported only when drawing;
the Agg canvas is used directly (no display, no pyplot state). Axes are metres in the Plan's local
frame (x east, y north, the sensor at (0, 0)), equal aspect.
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np

from ..atomic import write_bytes_atomic
from ..errors import InputError
from ..geo import LocalFrame
from ..mission.items import MAV_CMD_NAV_LOITER_TURNS
from ..mission.plan import Plan

INSTALL_HINT = "a .png route needs matplotlib: pip install 'loiterpath[plot]'"


def heading_marker(theta_rad: float):
    """A matplotlib marker: a long, narrow triangle pointing along math heading ``theta_rad``.

    (An equilateral triangle marker is ambiguous: it points three ways at most angles.)
    """
    from matplotlib.path import Path as MplPath

    c, s = math.cos(theta_rad), math.sin(theta_rad)
    pts = [(1.0, 0.0), (-0.7, 0.45), (-0.7, -0.45), (1.0, 0.0)]
    verts = [(x * c - y * s, x * s + y * c) for x, y in pts]
    return MplPath(verts, [MplPath.MOVETO, MplPath.LINETO, MplPath.LINETO, MplPath.CLOSEPOLY])


def write_route_png(plan: Plan, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Draw ``plan``'s route to a PNG at ``path`` (atomically); InputError if matplotlib is missing."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    fig = Figure(figsize=(7.5, 7.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    path_obj = plan.path
    pts = path_obj.sample(max(path_obj.length / 2000.0, 0.5)) if path_obj.length > 0 else \
        np.asarray([path_obj.start])
    a = np.linspace(0.0, 2.0 * math.pi, 361)
    rho = plan.turn_radius_m
    for centre in path_obj.arc_centers():
        if centre is not None:
            ax.plot(centre[0] + rho * np.cos(a), centre[1] + rho * np.sin(a), color="0.85", lw=0.8)
    R = plan.circle_radius_m
    ax.plot(R * np.cos(a), R * np.sin(a), ":", color="tab:blue", lw=1.6,
            label=f"loiter R {R:.0f} m flown ({plan.direction}), {plan.commanded_radius_m:.0f} m commanded")
    k = 1.0 if plan.direction == "ccw" else -1.0
    ax.annotate("", xy=(-k * 0.3 * R, R * 1.06), xytext=(k * 0.3 * R, R * 1.06),
                arrowprops=dict(arrowstyle="->", color="tab:blue", lw=1.5))
    ax.plot(pts[:, 0], pts[:, 1], color="black", lw=1.6,
            label=f"path {path_obj.word or '-'}, {path_obj.length:.0f} m, turn radius {rho:.0f} m")
    frame = LocalFrame(plan.origin_lat, plan.origin_lon)
    items = plan.mission.nav_items
    loiters = [it for it in items if it.command == MAV_CMD_NAV_LOITER_TURNS and it.param1 == 0]
    others = [it for it in items if it not in loiters and (it.lat_deg or it.lon_deg)]
    if others:
        x, y = frame.to_local(np.array([it.lat_deg for it in others]), np.array([it.lon_deg for it in others]))
        ax.plot(x, y, "s", mfc="white", mec="black", ms=6, ls="none", label="mission items")
    if loiters:
        x, y = frame.to_local(np.array([it.lat_deg for it in loiters]), np.array([it.lon_deg for it in loiters]))
        ax.plot(x, y, "o", mfc="white", mec="tab:orange", ms=6, ls="none", label="0-turn loiter (arc centre)")
    sx, sy, sth = path_obj.start
    ax.plot([sx], [sy], marker=heading_marker(sth), color="black", ms=14, ls="none", label="start")
    ax.plot([0], [0], "+", color="tab:blue", ms=12, mew=2, label="sensor")
    xs = np.concatenate([pts[:, 0], [-R, R]])
    ys = np.concatenate([pts[:, 1], [-R, R]])
    h = 0.55 * max(xs.max() - xs.min(), ys.max() - ys.min(), 1.0)
    cx, cy = 0.5 * (xs.max() + xs.min()), 0.5 * (ys.max() + ys.min())
    ax.set_xlim(cx - h, cx + h)
    ax.set_ylim(cy - h, cy + h)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, color="0.92")
    ax.set_xlabel("east of the sensor (m)")
    ax.set_ylabel("north of the sensor (m)")
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    ax.set_title(f"{plan.encoding} encoding, {len(plan.mission)} items ({plan.autopilot}); "
                 f"expected {plan.expected_time_s:.0f} s", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return write_bytes_atomic(path, buf.getvalue())
