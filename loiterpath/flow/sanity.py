"""Refuse a plan the observed state cannot justify, before anything is uploaded.

A stale or garbled state (queued telemetry, a clock misread) shows as a start far from where the
aircraft can be by the moment, or as a path much longer than the geometry needs. Such a plan is a
clear error, never flown.
"""

from __future__ import annotations

import math

from ..errors import OperationError
from ..geo import WGS84
from .moment import HandoverMoment
from .observe import AircraftState

#: the longest a hand-over moment may lie ahead of the state, vehicle seconds
MAX_HORIZON_S = 180.0
#: slack (m) on the distance the aircraft can cover by the moment
START_SLACK_M = 50.0


def path_length_bound_m(start_to_centre_m: float, radius_m: float, turn_radius_m: float) -> float:
    """A generous upper bound on the shortest path to the circle: reach the circle's far side along
    a straight line after turning around twice (a full circle of the turn radius each), then half
    the circle. The optimum is far below it; a plan above it comes from a wrong state."""
    return start_to_centre_m + radius_m + 4.0 * math.pi * turn_radius_m + math.pi * radius_m


def check_start(start_lat: float, start_lon: float, state: AircraftState, moment: HandoverMoment) -> None:
    """:class:`OperationError` when the moment or a plan's start cannot follow from ``state``."""
    horizon = moment.vehicle_s - state.time_s
    if not (0.0 <= horizon <= MAX_HORIZON_S):
        raise OperationError(f"the hand-over moment lies {horizon:.1f} s of vehicle time after the newest "
                             f"position (allowed 0..{MAX_HORIZON_S:g} s): the vehicle clock is misread; not flown")
    reach = state.groundspeed_ms * horizon * 1.2 + START_SLACK_M
    _, _, start_off = WGS84.inv(state.lon_deg, state.lat_deg, start_lon, start_lat)
    if start_off > reach:
        raise OperationError(f"the plan starts {start_off:.0f} m from the aircraft, which can fly at most "
                             f"{reach:.0f} m by the hand-over moment: the state is stale; not flown")


def check_plan(plan, state: AircraftState, moment: HandoverMoment, *, sensor_lat: float,
               sensor_lon: float) -> None:
    """:class:`OperationError` naming what is implausible about ``plan`` from ``state`` at ``moment``."""
    check_start(plan.start_lat, plan.start_lon, state, moment)
    _, _, to_centre = WGS84.inv(plan.start_lon, plan.start_lat, sensor_lon, sensor_lat)
    bound = path_length_bound_m(to_centre, plan.circle_radius_m, plan.turn_radius_m)
    if plan.expected_length_m > bound:
        raise OperationError(f"the planned path is {plan.expected_length_m:.0f} m for a sensor {to_centre:.0f} m "
                             f"away (at most {bound:.0f} m is ever needed): the state is wrong; not flown")
