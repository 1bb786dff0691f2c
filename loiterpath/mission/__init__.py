"""From path to mission: waypoints, loiter items and the Plan (see :mod:`loiterpath.mission.plan`)."""

from .items import Mission, MissionItem
from .plan import Plan

__all__ = ["Mission", "MissionItem", "Plan"]
from .planner import make_plan  # noqa: E402,F401  (issue 3: the planner)
