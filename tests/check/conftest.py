"""Fixtures for the checker's tests: hand-built plans (a path ending tangent to the circle)."""

from __future__ import annotations

import math

import pytest

from loiterpath.check.synthetic import plan_for_path
from loiterpath.dubins.path import DubinsPath, Segment

RHO = 50.0
R = 100.0


def sls_path(direction: str = "ccw") -> DubinsPath:
    """S 400 m east, a quarter turn, S 600 m north/south onto the circle of radius R at (+-R, 0)."""
    if direction == "ccw":
        # arrive at (100, 0) heading north: tangent of a ccw circle there
        return DubinsPath((-350.0, -650.0, 0.0), (Segment("S", 400.0), Segment("L", RHO * math.pi / 2),
                                                   Segment("S", 600.0)), RHO, "ccw")
    # mirror in x: arrive at (-100, 0) heading north, tangent of a cw circle there
    return DubinsPath((350.0, -650.0, math.pi), (Segment("S", 400.0), Segment("R", RHO * math.pi / 2),
                                                  Segment("S", 600.0)), RHO, "cw")


@pytest.fixture
def plan_ccw():
    return plan_for_path(sls_path("ccw"), R, "ccw", groundspeed_ms=22.0)


@pytest.fixture
def plan_cw():
    return plan_for_path(sls_path("cw"), R, "cw", groundspeed_ms=22.0)
