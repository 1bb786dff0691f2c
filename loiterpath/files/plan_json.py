"""The Plan itself as JSON (``Plan.to_dict`` / ``Plan.from_dict``), so a later check needs only it.

Strict JSON: a NaN mission param (allowed in some items' param4) is written as ``null`` and read
back as NaN; every other number round-trips exactly (float64 through ``repr``).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from ..atomic import write_text_atomic
from ..errors import InputError
from ..mission.items import check_items
from ..mission.plan import Plan
from ._text import read_text


def _mission_params(d: dict):
    mission = d.get("mission") if isinstance(d, dict) else None
    items = mission.get("items") if isinstance(mission, dict) else None
    return [it for it in items if isinstance(it, dict) and isinstance(it.get("params"), list)] \
        if isinstance(items, list) else []


def dumps(plan: Plan) -> str:
    """The Plan's JSON text (indented, NaN mission params as null)."""
    d = plan.to_dict()
    for it in _mission_params(d):
        it["params"] = [None if isinstance(v, float) and math.isnan(v) else v for v in it["params"]]
    return json.dumps(d, indent=2, allow_nan=False) + "\n"


def loads(text: str, source: str = "plan") -> Plan:
    """A Plan from JSON text; :class:`InputError` naming ``source`` on bad content."""
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{source}: not valid JSON ({exc})") from exc
    for it in _mission_params(d):
        it["params"] = [math.nan if v is None else v for v in it["params"]]
    try:
        plan = Plan.from_dict(d)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise InputError(f"{source}: {exc}") from exc
    check_items(plan.mission, f"{source}: mission")
    return plan


def write_plan_json(plan: Plan, path: str | os.PathLike) -> Path:
    """Write ``plan`` as JSON at ``path``, atomically. Returns the path."""
    return write_text_atomic(path, dumps(plan))


def read_plan_json(path: str | os.PathLike) -> Plan:
    """Read a Plan JSON file; :class:`InputError` naming the file when unreadable or malformed."""
    return loads(read_text(path), source=str(path))
