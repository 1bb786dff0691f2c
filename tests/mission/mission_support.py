"""Shared values for the mission tests (a module with a unique name: conftest modules collide)."""

from __future__ import annotations

HOME = (-35.363262, 149.165237, 584.0)
SENSOR = (-35.363262, 149.175237)


def base_kwargs(**over):
    """make_plan keyword arguments for a 2-3 km route flown at the SITL figures."""
    kw = dict(start_lat=-35.3550, start_lon=149.1500, start_alt_m=100.0, heading_deg=90.0,
              sensor_lat=SENSOR[0], sensor_lon=SENSOR[1], radius_m=120.0, loiter_alt_m=120.0,
              airspeed_ms=22.0, bank_limit_deg=65.0, home=HOME)
    kw.update(over)
    return kw
