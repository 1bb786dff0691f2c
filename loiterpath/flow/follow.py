"""Follow the new mission until the loiter is captured (and, with ``until="turns"``, its turns flown).

Captured: on the flown circle within max(8 %, 5 m), course within 20 deg of the tangent in the
planned direction, held for 5 s of vehicle time, once the mission is at the loiter item. With
``until="turns"`` it then follows MISSION_ITEM_REACHED / MISSION_CURRENT until the target
``NAV_LOITER_TURNS`` is completed and the aircraft has swept the planned turns about the sensor
since the capture (30 deg margin; what the checker counts), bounded by 1.3 x the plan's wind-aware
lap time per turn + 15 s.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Optional

from ..errors import OperationError
from ..geo import WGS84
from ..progress import ProgressCallback

CAPTURE_RADIUS_FRACTION = 0.08
CAPTURE_RADIUS_MIN_M = 5.0
CAPTURE_HEADING_DEG = 20.0
CAPTURE_HOLD_S = 5.0
LOITER_COMMANDS = (17, 18, 19)
#: with ``until="turns"``, angle (deg) swept about the sensor beyond the planned turns before stopping
SWEEP_MARGIN_DEG = 30.0


def _wrap180(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def loiter_item_index(mission, sensor_lat: float, sensor_lon: float, *, after: int = 0) -> int:
    """Index of the first loiter item centred on the sensor (within 2 m), after item ``after``."""
    for i, it in enumerate(mission.items):
        if it.command in LOITER_COMMANDS and i > max(after, 0 if mission.has_home else -1):
            _, _, d = WGS84.inv(sensor_lon, sensor_lat, it.lon_deg, it.lat_deg)
            if d <= 2.0:
                return i
    raise OperationError("the plan's mission has no loiter item at the sensor")


def on_circle(sample, sensor_lat: float, sensor_lon: float, radius_m: float, direction: str) -> bool:
    """True when ``sample`` is on the circle (max(8 %, 5 m)) flying its tangent within 20 deg."""
    az, _, d = WGS84.inv(sensor_lon, sensor_lat, sample.lon_deg, sample.lat_deg)
    if abs(d - radius_m) > max(CAPTURE_RADIUS_FRACTION * radius_m, CAPTURE_RADIUS_MIN_M):
        return False
    tangent = az + (90.0 if direction == "cw" else -90.0)
    return abs(_wrap180(sample.course_deg - tangent)) <= CAPTURE_HEADING_DEG


def loiter_lap_time_s(plan) -> float:
    """Vehicle seconds for one turn of the plan's circle in its wind.

    The planner's ``extra["loiter_turn_time_s"]`` when present, else the ground speed integrated
    around the circle: along the tangent t the ground speed is ``w.t + sqrt(V^2 - (w x t)^2)``.
    """
    extra = plan.extra if isinstance(plan.extra, dict) else {}
    t = extra.get("loiter_turn_time_s")
    if isinstance(t, (int, float)) and math.isfinite(t) and t > 0:
        return float(t)
    v = extra.get("true_airspeed_ms") or plan.airspeed_ms or plan.groundspeed_ms
    we, wn = (float(c) for c in (plan.wind_ms or (0.0, 0.0)))
    r = plan.circle_radius_m
    steps = 360
    total = 0.0
    for k in range(steps):
        psi = 2 * math.pi * (k + 0.5) / steps  # compass course along the tangent
        te, tn = math.sin(psi), math.cos(psi)
        along = we * te + wn * tn
        cross = we * tn - wn * te
        gs = along + math.sqrt(max(v * v - cross * cross, 0.0))
        total += (2 * math.pi * r / steps) / max(gs, 1.0)
    return total


def hold_follows(mission, loiter_seq: int) -> bool:
    """True when the next navigation item after the target loiter is a loiter at the same centre."""
    items = mission.items
    for it in items[loiter_seq + 1:]:
        if it.command in LOITER_COMMANDS:
            _, _, d = WGS84.inv(items[loiter_seq].lon_deg, items[loiter_seq].lat_deg, it.lon_deg, it.lat_deg)
            return d <= 2.0
        if it.command < 100:  # another navigation command (waypoint, RTL, land, ...); DO/CONDITION are >= 112
            return False
    return False


@dataclass(frozen=True)
class FollowResult:
    """``capture_vehicle_s``: vehicle seconds from the mission start to the capture (None: not captured)."""

    captured: bool
    capture_vehicle_s: Optional[float]
    flight_wall_s: float
    notes: tuple[str, ...] = ()


def follow(link, observer, plan, *, sensor_lat: float, sensor_lon: float, loiter_seq: int,
           start_vehicle_s: float, clock_rate: float, turns: float, until: str,
           capture_timeout_s: Optional[float] = None, progress: Optional[ProgressCallback] = None) -> FollowResult:
    """Follow the flight (see the module doc); raises :class:`LinkLost` after 10 s without a position."""
    notes: list[str] = []
    timeout_v = capture_timeout_s if capture_timeout_s is not None else max(60.0, 3.0 * plan.expected_time_s)
    lap_v = loiter_lap_time_s(plan)
    sweep_turns = float(turns) if float(turns) > 0 else 1.0
    sweep_goal = sweep_turns * 360.0 + SWEEP_MARGIN_DEG
    turns_v = (sweep_turns * lap_v * 1.3 + CAPTURE_HOLD_S + 10.0) if until == "turns" else 0.0
    hold_after = hold_follows(plan.mission, loiter_seq)
    captured = False
    capture_t = None
    held_since = None
    sweep = 0.0
    last_az = None
    item_done = False
    cw = plan.direction == "cw"
    t_follow = time.monotonic()
    wall_limit = (timeout_v + turns_v) / max(clock_rate, 1e-3) + 10.0
    last_seen = time.monotonic()
    while time.monotonic() - t_follow < wall_limit:
        link.recv(0.1)
        batch = observer.take_new()
        if batch:
            last_seen = time.monotonic()
        elif time.monotonic() - last_seen > 10.0:
            from ..link.errors import LinkLost
            raise LinkLost("lost link: no position from the vehicle for 10 s while it flies the new mission "
                           "(the mission itself was uploaded and verified)")
        done = False
        if not item_done and any(r >= loiter_seq for r in observer.reached):
            item_done = True
        for s in batch:
            if s.time_s < start_vehicle_s:
                continue
            if s.mission_seq is not None and s.mission_seq > loiter_seq:
                item_done = True
            if held_since is not None:
                az = WGS84.inv(sensor_lon, sensor_lat, s.lon_deg, s.lat_deg)[0]
                if last_az is not None:
                    sweep += _wrap180(az - last_az) * (1.0 if cw else -1.0)
                last_az = az
            if captured:
                if ((item_done and (sweep >= sweep_goal or not hold_after))
                        or s.time_s - (start_vehicle_s + capture_t) >= turns_v):
                    done = True
                continue
            if s.time_s - start_vehicle_s > timeout_v:
                done = True
                break
            seq = s.mission_seq if s.mission_seq is not None else -1
            if progress is not None:
                progress(min(max(seq, 0), loiter_seq), loiter_seq, f"flying item {max(seq, 0)}")
            if seq >= loiter_seq and on_circle(s, sensor_lat, sensor_lon, plan.circle_radius_m, plan.direction):
                if held_since is None:
                    held_since = s.time_s
                    sweep = 0.0
                    last_az = WGS84.inv(sensor_lon, sensor_lat, s.lon_deg, s.lat_deg)[0]
                if s.time_s - held_since >= CAPTURE_HOLD_S:
                    captured = True
                    capture_t = held_since - start_vehicle_s
                    if until == "capture":
                        done = True
                        break
            else:
                held_since = None
                last_az = None
        if done:
            break
    if not captured:
        notes.append(f"loiter not captured within {timeout_v:.0f} s of vehicle time")
    elif until == "turns" and not (item_done and (sweep >= sweep_goal or not hold_after)):
        notes.append(f"stopped following after {turns_v:.0f} s of vehicle time from the capture: "
                     f"{sweep / 360.0:.2f} turns flown, the loiter item "
                     f"{'completed' if item_done else 'not reported complete'}")
    return FollowResult(captured, capture_t, time.monotonic() - t_follow, tuple(notes))
