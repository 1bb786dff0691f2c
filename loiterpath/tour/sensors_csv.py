"""Read sensors from CSV: a header ``lat,lon,radius_m,turns,direction,alt_m`` (any column order;
``turns`` default 1, ``direction`` default either, ``alt_m`` default the caller's), one sensor a
row; lat/lon degrees, radius_m the circle to fly (m), turns >= 0, direction cw/ccw/either, alt_m
above home (m). Blank lines and lines starting with # are skipped. Errors name the line."""

from __future__ import annotations

import csv
import io
import math
import os
from typing import Union

from ..errors import InputError
from ..mission.tour_plan import Sensor

REQUIRED = ("lat", "lon", "radius_m")
OPTIONAL = ("turns", "direction", "alt_m")


def read_sensors(path: Union[str, os.PathLike], default_alt_m: float = 100.0) -> list[Sensor]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file") from None
    return parse_sensors(text, str(path), default_alt_m)


def parse_sensors(text: str, name: str = "sensors", default_alt_m: float = 100.0) -> list[Sensor]:
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{name}: no header (expected {','.join(REQUIRED + OPTIONAL)})")
    head_no, head = lines[0]
    cols = [c.strip().lower() for c in next(csv.reader([head]))]
    missing = [c for c in REQUIRED if c not in cols]
    unknown = [c for c in cols if c not in REQUIRED + OPTIONAL]
    if missing or unknown:
        what = f"missing column {', '.join(missing)}" if missing else f"unknown column {', '.join(unknown)}"
        raise InputError(f"{name}:{head_no}: {what} (header must be {','.join(REQUIRED + OPTIONAL)})")
    out = []
    for no, ln in lines[1:]:
        vals = next(csv.reader(io.StringIO(ln)))
        if len(vals) != len(cols):
            raise InputError(f"{name}:{no}: {len(vals)} fields, the header has {len(cols)}")
        row = dict(zip(cols, (v.strip() for v in vals)))

        def num(key, default=None):
            v = row.get(key, "")
            if v == "" and default is not None:
                return default
            try:
                f = float(v)
            except ValueError:
                raise InputError(f"{name}:{no}: {key} must be a number, got {v!r}") from None
            if not math.isfinite(f):
                raise InputError(f"{name}:{no}: {key} must be finite, got {v!r}")
            return f

        lat, lon, radius = num("lat"), num("lon"), num("radius_m")
        if abs(lat) > 90 or abs(lon) > 180:
            raise InputError(f"{name}:{no}: lat/lon out of range ({lat:g}, {lon:g})")
        if radius <= 0:
            raise InputError(f"{name}:{no}: radius_m must be > 0, got {radius:g}")
        turns = num("turns", 1.0)
        if turns < 0 or turns != int(turns) or turns > 255:
            raise InputError(f"{name}:{no}: turns must be a whole number 0-255, got {turns:g}")
        direction = (row.get("direction") or "either").lower()
        if direction not in ("cw", "ccw", "either"):
            raise InputError(f"{name}:{no}: direction must be cw, ccw or either, got {direction!r}")
        out.append(Sensor(lat, lon, radius, turns, direction, num("alt_m", float(default_alt_m))))
    if not out:
        raise InputError(f"{name}: no sensors after the header")
    return out
