"""Fixtures for the checker's tests: hand-built plans (a path ending tangent to the circle)."""

from __future__ import annotations

import pytest
from _check_support import R, sls_path

from loiterpath.check.synthetic import plan_for_path


@pytest.fixture
def plan_ccw():
    return plan_for_path(sls_path("ccw"), R, "ccw", groundspeed_ms=22.0)


@pytest.fixture
def plan_cw():
    return plan_for_path(sls_path("cw"), R, "cw", groundspeed_ms=22.0)
