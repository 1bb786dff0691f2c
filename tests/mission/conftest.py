"""Fixtures for the mission tests; shared values live in ``mission_support``."""

from __future__ import annotations

import pytest

from mission_support import base_kwargs


@pytest.fixture
def plan_kwargs():
    return base_kwargs
