"""Write a :class:`~loiterpath.mission.tour_plan.TourPlan` to files; the format comes from the suffix
(.waypoints, .plan, .json, .geojson, .kml, .png). Every path is checked before anything is written,
each file is written atomically (whole or not at all)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Sequence, Union

import numpy as np

from ..atomic import write_bytes_atomic, write_text_atomic
from ..errors import InputError
from ..files import check_output_path, format_of, qgc_plan, wpl


def _route_lines(tour, step_m: float = 10.0):
    """Legs (lat, lon) polylines and loiter circles (lat, lon) rings, in visit order."""
    frame = tour.local_frame()
    legs = []
    for p in tour.legs:
        pts = p.sample(step_m)
        lat, lon = frame.to_geodetic(pts[:, 0], pts[:, 1])
        legs.append(np.column_stack([np.atleast_1d(lat), np.atleast_1d(lon)]))
    rings = []
    a = np.linspace(0.0, 2.0 * math.pi, 73)
    for k, idx in enumerate(tour.order):
        s = tour.sensors[idx]
        cx, cy = frame.to_local(s.lat, s.lon)
        r = tour.circle_radius_m[k]
        lat, lon = frame.to_geodetic(cx + r * np.cos(a), cy + r * np.sin(a))
        rings.append(np.column_stack([lat, lon]))
    return legs, rings


def geojson_text(tour) -> str:
    legs, rings = _route_lines(tour)
    feats = []
    for k, leg in enumerate(legs):
        feats.append({"type": "Feature", "properties": {"kind": "leg", "leg": k, "word": tour.legs[k].word,
                                                        "length_m": tour.legs[k].length},
                      "geometry": {"type": "LineString", "coordinates": [[float(lo), float(la)] for la, lo in leg]}})
    for k, ring in enumerate(rings):
        feats.append({"type": "Feature", "properties": {"kind": "loiter", "visit": k + 1, "sensor": tour.order[k] + 1,
                                                        "direction": tour.directions[k],
                                                        "radius_m": tour.circle_radius_m[k]},
                      "geometry": {"type": "Polygon", "coordinates": [[[float(lo), float(la)] for la, lo in ring]]}})
    return json.dumps({"type": "FeatureCollection", "features": feats}, indent=1)


def kml_text(tour) -> str:
    legs, rings = _route_lines(tour)
    marks = []
    for k, leg in enumerate(legs):
        coords = " ".join(f"{lo:.7f},{la:.7f}" for la, lo in leg)
        marks.append(f"<Placemark><name>leg {k}</name><LineString><coordinates>{coords}</coordinates></LineString></Placemark>")
    for k, ring in enumerate(rings):
        coords = " ".join(f"{lo:.7f},{la:.7f}" for la, lo in ring)
        marks.append(f"<Placemark><name>visit {k + 1}: sensor {tour.order[k] + 1} {tour.directions[k]}</name>"
                     f"<LineString><coordinates>{coords}</coordinates></LineString></Placemark>")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
            "<name>loiterpath tour</name>" + "".join(marks) + "</Document></kml>\n")


def png_bytes(tour) -> bytes:
    import io

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = tour.local_frame()
    fig, ax = plt.subplots(figsize=(8, 8))
    for p in tour.legs:
        pts = p.sample(10.0)
        ax.plot(pts[:, 0], pts[:, 1], color="tab:blue", lw=1.2)
    a = np.linspace(0.0, 2.0 * math.pi, 145)
    for k, idx in enumerate(tour.order):
        s = tour.sensors[idx]
        cx, cy = frame.to_local(s.lat, s.lon)
        r = tour.circle_radius_m[k]
        ax.plot(cx + r * np.cos(a), cy + r * np.sin(a), color="tab:orange", lw=1.0)
        ax.annotate(f"{k + 1} {tour.directions[k]}", (cx, cy), ha="center", va="center", fontsize=8)
    x0, y0, th0 = tour.extra["start_local"]
    ax.plot([x0], [y0], "k^")
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(f"tour of {len(tour.order)} sensors: {tour.length_m:,.0f} m ({tour.method})")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def write_tour(tour, paths: Union[str, os.PathLike, Sequence[Union[str, os.PathLike]]]) -> list[Path]:
    """Write ``tour`` to each of ``paths`` (format from the suffix); all are checked first."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    targets = [check_output_path(p) for p in paths]
    out = []
    for t in targets:
        fmt = format_of(t)
        if fmt == "waypoints":
            out.append(wpl.write_waypoints(tour.mission, t, home=tour.home))
        elif fmt == "qgc-plan":
            out.append(qgc_plan.write_qgc_plan(tour.mission, t, home=tour.home, cruise_speed_ms=tour.airspeed_ms))
        elif fmt == "plan-json":
            out.append(write_text_atomic(t, tour.to_json() + "\n"))
        elif fmt == "geojson":
            out.append(write_text_atomic(t, geojson_text(tour) + "\n"))
        elif fmt == "kml":
            out.append(write_text_atomic(t, kml_text(tour)))
        elif fmt == "png":
            out.append(write_bytes_atomic(t, png_bytes(tour)))
        else:  # pragma: no cover - format_of knows only these
            raise InputError(f"{t}: cannot write a tour as {fmt}")
    return out


def read_tour(path: Union[str, os.PathLike]):
    """The :class:`~loiterpath.mission.tour_plan.TourPlan` of a tour ``.json``; InputError naming the file."""
    from ..files._text import read_text
    from ..mission.tour_plan import TourPlan

    from ..mission.items import check_items

    text = read_text(path)
    try:
        tour = TourPlan.from_dict(json.loads(text))
    except (json.JSONDecodeError, ValueError) as exc:
        raise InputError(f"{path}: {exc}") from None
    check_items(tour.mission, f"{path}: mission")
    return tour


def is_tour_file(path: Union[str, os.PathLike]) -> bool:
    """Whether ``path`` (a .json) holds a loiterpath tour (read_mission's hook; False on any doubt)."""
    from ..mission.tour_plan import TOUR_FORMAT

    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError:
        return False
    return f'"format": "{TOUR_FORMAT}"'.encode() in head
