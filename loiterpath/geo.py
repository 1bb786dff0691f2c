"""Earth frame: a local azimuthal-equidistant frame on the sensor, built once with pyproj.

Local frame: x east, y north, metres, origin at (lat0, lon0); distances and azimuths from the origin
are true (geodesic). Compass heading: degrees from north, clockwise. Math heading: radians from
east (+x), counter-clockwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pyproj import Geod, Transformer

from .errors import InputError

WGS84 = Geod(ellps="WGS84")


def check_lat_lon(lat, lon, name: str = "position") -> None:
    """Raise :class:`InputError` unless lat is in [-90, 90] and lon in [-180, 180], all finite."""
    lat = np.asarray(lat, dtype=float)
    lon = np.asarray(lon, dtype=float)
    if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(lon))):
        raise InputError(f"{name}: latitude and longitude must be finite numbers")
    if np.any(np.abs(lat) > 90.0):
        raise InputError(f"{name}: latitude must be within -90..90 degrees, got {lat.max() if lat.ndim else float(lat)}")
    if np.any(np.abs(lon) > 180.0):
        raise InputError(f"{name}: longitude must be within -180..180 degrees")


def compass_to_math(heading_deg):
    """Compass heading (deg from north, clockwise) -> math heading (rad from east, ccw) in [0, 2pi)."""
    return np.mod(np.radians(90.0 - np.asarray(heading_deg, dtype=float)), 2.0 * math.pi)


def math_to_compass(theta_rad):
    """Math heading (rad from east, ccw) -> compass heading (deg from north, clockwise) in [0, 360)."""
    return np.mod(90.0 - np.degrees(np.asarray(theta_rad, dtype=float)), 360.0)


@dataclass(frozen=True)
class LocalFrame:
    """Azimuthal-equidistant frame centred on (``lat0``, ``lon0``) in degrees; one reusable Transformer."""

    lat0: float
    lon0: float
    _fwd: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_lat_lon(self.lat0, self.lon0, "frame origin")
        crs = f"+proj=aeqd +lat_0={self.lat0!r} +lon_0={self.lon0!r} +datum=WGS84 +units=m +no_defs"
        object.__setattr__(self, "_fwd", Transformer.from_crs("EPSG:4326", crs, always_xy=True))

    def to_local(self, lat, lon):
        """(lat, lon) degrees -> (x east, y north) metres; scalars or arrays."""
        x, y = self._fwd.transform(lon, lat)
        return x, y

    def to_geodetic(self, x, y):
        """(x east, y north) metres -> (lat, lon) degrees; scalars or arrays."""
        lon, lat = self._fwd.transform(x, y, direction="INVERSE")
        return lat, lon
