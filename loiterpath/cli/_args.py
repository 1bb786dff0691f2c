"""Parsing of comma-separated command-line values (``LAT,LON``, ``LAT,LON,ALT``, ``E,N``) shared by the commands."""

from __future__ import annotations

import math

from ..errors import InputError


def comma_floats(text: str) -> tuple[float, ...]:
    """``"a,b,c"`` -> ``(a, b, c)`` as floats (spaces around a value are fine); ValueError if one is not a number."""
    return tuple(float(v) for v in str(text).split(","))


def finite_floats(text: str, n: int, option: str) -> tuple[float, ...]:
    """Exactly ``n`` comma-separated finite numbers, else :class:`InputError` naming ``option``."""
    try:
        vals = comma_floats(text)
    except ValueError as exc:
        raise InputError(f"{option}: expected {n} comma-separated numbers, got {text!r}") from exc
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{option}: expected {n} comma-separated finite numbers, got {text!r}")
    return vals


def lat_lon(text: str, option: str) -> tuple[float, float]:
    """``LAT,LON`` in degrees, checked for range; :class:`InputError` naming ``option``."""
    from ..geo import check_lat_lon

    try:
        lat, lon = comma_floats(text)
    except ValueError:
        raise InputError(f"{option} must be LAT,LON in degrees, got {text!r}") from None
    check_lat_lon(lat, lon, option)
    return lat, lon
