"""Fixtures for the file-format tests: Plans and Missions built by hand (no planner needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loiterpath.dubins.path import DubinsPath, Segment
from loiterpath.geo import LocalFrame
from loiterpath.mission.items import (
    MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, Mission, MissionItem,
)
from loiterpath.mission.plan import Plan

SENSOR = (47.3977, 8.5456)
HOME = (47.3800, 8.5200, 488.0)


def build_plan(autopilot: str = "ardupilot", direction: str = "cw", n_waypoints: int = 12,
               nan_param4: bool = False, home=HOME) -> Plan:
    """An RSL-like path ending on a 160 m circle about the sensor, sampled into waypoints."""
    lat0, lon0 = SENSOR
    frame = LocalFrame(lat0, lon0)
    path = DubinsPath((-1400.0, -600.0, 0.4),
                      (Segment("R", 180.0), Segment("S", 1100.0), Segment("L", 210.0)),
                      120.0, direction)
    s = np.linspace(0.0, path.length, n_waypoints + 1)[1:]
    poses = path.pose_at(s)
    lat, lon = frame.to_geodetic(poses[:, 0], poses[:, 1])
    alt = np.linspace(80.0, 120.0, n_waypoints)
    radius = 150.0 if direction == "cw" else -150.0
    items = []
    if autopilot == "ardupilot":
        items.append(MissionItem(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, lat_deg=home[0], lon_deg=home[1],
                                 alt_m=home[2], current=True))
    p4 = math.nan if nan_param4 else 0.0
    items += [MissionItem(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, param4=p4,
                          lat_deg=float(a), lon_deg=float(b), alt_m=float(c)) for a, b, c in zip(lat, lon, alt)]
    if autopilot == "ardupilot":
        items.append(MissionItem(MAV_CMD_NAV_LOITER_TURNS, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 3.0, 0.0, radius, 1.0,
                                 lat0, lon0, 120.0))
    else:
        items.append(MissionItem(MAV_CMD_NAV_LOITER_TIME, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 137.0, 0.0, radius, 1.0,
                                 lat0, lon0, 120.0))
    items.append(MissionItem(MAV_CMD_NAV_LOITER_UNLIM, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0.0, 0.0, radius, 0.0,
                             lat0, lon0, 120.0))
    slat, slon = frame.to_geodetic(*path.start[:2])
    return Plan(
        origin_lat=lat0, origin_lon=lon0, start_lat=float(slat), start_lon=float(slon), start_alt_m=80.0,
        start_heading_deg=float(90.0 - math.degrees(0.4)), path=path, circle_radius_m=160.0,
        commanded_radius_m=150.0, direction=direction, turn_radius_m=120.0, airspeed_ms=22.0,
        groundspeed_ms=22.0, loiter_alt_m=120.0, turns=3.0, after="loiter", encoding="waypoints",
        autopilot=autopilot, waypoints=np.column_stack([lat, lon, alt]),
        mission=Mission(tuple(items), autopilot=autopilot), expected_length_m=path.length,
        expected_time_s=path.length / 22.0, home=home, notes=("built by hand for tests",),
    )


@pytest.fixture
def plan() -> Plan:
    return build_plan()


@pytest.fixture(params=["ardupilot", "px4"])
def any_plan(request) -> Plan:
    return build_plan(autopilot=request.param, nan_param4=request.param == "px4")


@pytest.fixture
def make_plan():
    """The :func:`build_plan` factory, for tests that need variants."""
    return build_plan
