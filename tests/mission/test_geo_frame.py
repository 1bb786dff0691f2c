"""The local frame (loiterpath.geo): round trips and distances against pyproj.Geod."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pyproj import Geod

from loiterpath.errors import InputError
from loiterpath.geo import LocalFrame, check_lat_lon, compass_to_math, math_to_compass

GEOD = Geod(ellps="WGS84")


@pytest.mark.parametrize("lat0,lon0", [(-35.363262, 149.165237), (0.0, 0.0), (60.0, -150.0), (78.2, 15.6)])
def test_5km_route_round_trip_sub_centimetre(lat0, lon0):
    frame = LocalFrame(lat0, lon0)
    # a 5 km zig-zag route around the origin, a point every 10 m
    t = np.linspace(0.0, 5000.0, 501)
    x = t - 2500.0
    y = 800.0 * np.sin(t / 700.0)
    lat, lon = frame.to_geodetic(x, y)
    x2, y2 = frame.to_local(lat, lon)
    err = np.hypot(np.asarray(x2) - x, np.asarray(y2) - y)
    assert err.max() < 0.01


@pytest.mark.parametrize("lat0,lon0", [(-35.363262, 149.165237), (45.0, 7.0), (-70.0, 100.0)])
def test_distances_from_origin_match_geod(lat0, lon0):
    frame = LocalFrame(lat0, lon0)
    rng = np.random.default_rng(1)
    x = rng.uniform(-5000, 5000, 200)
    y = rng.uniform(-5000, 5000, 200)
    lat, lon = frame.to_geodetic(x, y)
    az, _, dist = GEOD.inv(np.full(200, lon0), np.full(200, lat0), lon, lat)
    local = np.hypot(x, y)
    assert np.max(np.abs(dist - local) / local) < 1e-6
    # azimuths from the origin are true as well (compass from north)
    local_az = np.degrees(np.arctan2(x, y))
    d_az = (az - local_az + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(d_az)) < 1e-6


def test_distances_between_route_points_match_geod_along_5km():
    lat0, lon0 = -35.363262, 149.165237
    frame = LocalFrame(lat0, lon0)
    # geodesic legs of 500 m laid out with Geod, measured in the frame: a 5 km route near the origin
    lons, lats = [lon0 - 0.02], [lat0 - 0.01]
    for k in range(10):
        lo, la, _ = GEOD.fwd(lons[-1], lats[-1], 60.0 + 25.0 * k, 500.0)
        lons.append(lo)
        lats.append(la)
    x, y = frame.to_local(np.array(lats), np.array(lons))
    leg_local = np.hypot(np.diff(x), np.diff(y))
    # an azimuthal-equidistant frame is exact only from its centre; elsewhere its scale error is
    # about (d/R)^2 / 6, below 1e-7 within a few km: leg lengths still agree to 1e-6
    assert np.max(np.abs(leg_local - 500.0) / 500.0) < 1e-6
    assert math.isclose(float(np.sum(leg_local)), 5000.0, rel_tol=1e-6)


def test_compass_math_conversions():
    assert float(compass_to_math(0.0)) == pytest.approx(math.pi / 2)
    assert float(compass_to_math(90.0)) == pytest.approx(0.0)
    assert float(math_to_compass(math.pi)) == pytest.approx(270.0)
    h = np.linspace(0, 359, 50)
    assert np.allclose(math_to_compass(compass_to_math(h)), h)


@pytest.mark.parametrize("lat,lon", [(91.0, 0.0), (-90.5, 0.0), (0.0, 181.0), (float("nan"), 0.0)])
def test_check_lat_lon_rejects(lat, lon):
    with pytest.raises(InputError, match="sensor"):
        check_lat_lon(lat, lon, "sensor")
