"""Scenarios for the end-to-end tests and the arrival benchmark: fly ``fly_to_sensor`` on the
embedded simulator from an airborne start and return what happened.

Geometry is given in metres east/north of the sensor. A scenario starts either in straight level
flight (``hold_radius_m`` None) or circling a holding point in GUIDED (like an aircraft waiting
for its task), which keeps the start where the scenario says (near, inside the circle) however
long the ground station takes before it plans. Wind is (east, north) m/s, the same in the
simulator and the planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from loiterpath.geo import LocalFrame

HOME = (-35.363262, 149.165237, 584.0)
#: the sensor, 2 km north-east of home (away from the RTL circle)
SENSOR = LocalFrame(HOME[0], HOME[1]).to_geodetic(1400.0, 1400.0)
SENSOR = (float(SENSOR[0]), float(SENSOR[1]))
SENSOR_FRAME = LocalFrame(*SENSOR)
ALT_M = 100.0
#: sim seconds per wall second; the physics step is fixed in sim time, so only the link latency
#: (measured and predicted by the flow) scales with it
SPEEDUP = 8.0
GUIDED = 15


@dataclass(frozen=True)
class Scenario:
    name: str
    start_en: tuple[float, float]        # start (straight) or holding centre, m east/north of the sensor
    heading_deg: float = 0.0             # straight start's compass heading
    hold_radius_m: Optional[float] = None  # GUIDED hold radius (commanded; + clockwise), None = straight
    radius_m: float = 150.0
    direction: str = "either"
    turn_radius_m: Optional[float] = None
    wind_en: tuple[float, float] = (0.0, 0.0)
    turns: int = 1
    where: str = "outside"               # "outside", "near" or "inside": asserted on the plan's start
    fly_options: dict = field(default_factory=dict)


def _latlon(e: float, n: float) -> tuple[float, float]:
    lat, lon = SENSOR_FRAME.to_geodetic(e, n)
    return float(lat), float(lon)


def start_scenario_simulator(sc: Scenario, speedup: float = SPEEDUP, seed: int = 0):
    """A started simulator flying the scenario's start (straight, or circling the hold)."""
    from loiterpath.sim import start_simulator

    if sc.hold_radius_m is None:
        lat, lon = _latlon(*sc.start_en)
        hdg = sc.heading_deg
    else:
        # on the hold circle's north point, flying its tangent (east for clockwise)
        flown = abs(sc.hold_radius_m) * 1.05 + 10.0
        lat, lon = _latlon(sc.start_en[0], sc.start_en[1] + flown)
        hdg = 90.0 if sc.hold_radius_m > 0 else 270.0
    # the flight model takes the wind as (east, north), like the planner
    handle = start_simulator(home=HOME, speedup=speedup, seed=seed, wind_ms=sc.wind_en,
                             airborne=(lat, lon, ALT_M, hdg))
    if sc.hold_radius_m is not None:
        clat, clon = _latlon(*sc.start_en)
        with handle.lock:
            handle.vehicle.set_guided_target(clat, clon, ALT_M, sc.hold_radius_m)
            handle.vehicle.set_mode(GUIDED)
    return handle


def fly_scenario(sc: Scenario, tlog_path=None, speedup: float = SPEEDUP, seed: int = 0):
    """Fly ``sc`` with the ground-station flow; returns the FlyResult."""
    from loiterpath.fly import fly_to_sensor
    from loiterpath.link import connect

    handle = start_scenario_simulator(sc, speedup, seed)
    try:
        with connect(handle.connection_string, timeout_s=10.0) as link:
            kw = dict(state_window_s=0.5)
            kw.update(sc.fly_options)
            if sc.turn_radius_m is not None:
                kw["turn_radius_m"] = sc.turn_radius_m
            return fly_to_sensor(link, sensor_lat=SENSOR[0], sensor_lon=SENSOR[1], radius_m=sc.radius_m,
                                 loiter_alt_m=ALT_M, direction=sc.direction, turns=sc.turns,
                                 wind_ms=sc.wind_en, record_tlog=tlog_path, until="turns", **kw)
    finally:
        handle.stop()


def start_distance_m(plan) -> float:
    """Distance (m) of the plan's start from the sensor."""
    x, y = SENSOR_FRAME.to_local(plan.start_lat, plan.start_lon)
    return math.hypot(float(x), float(y))


SCENARIOS = [
    Scenario("outside-cw", (-900.0, -900.0), heading_deg=0.0, radius_m=150.0, direction="cw"),
    Scenario("outside-ccw", (1100.0, 300.0), heading_deg=270.0, radius_m=120.0, direction="ccw"),
    Scenario("outside-either-tailwind-start", (0.0, 1200.0), heading_deg=90.0, radius_m=180.0),
    Scenario("near-cw", (0.0, -260.0), hold_radius_m=80.0, radius_m=150.0, direction="cw", where="near"),
    Scenario("near-ccw-hold-ccw", (280.0, 0.0), hold_radius_m=-80.0, radius_m=150.0, direction="ccw",
             where="near"),
    Scenario("inside-ccw", (40.0, 0.0), hold_radius_m=80.0, radius_m=250.0, direction="ccw", where="inside"),
    Scenario("inside-either", (-40.0, -30.0), hold_radius_m=-80.0, radius_m=250.0, where="inside"),
    Scenario("rho-close-to-r", (-1000.0, 400.0), heading_deg=180.0, radius_m=150.0, direction="cw",
             turn_radius_m=130.0),
    Scenario("rho-below-r", (800.0, -900.0), heading_deg=45.0, radius_m=250.0, direction="ccw",
             turn_radius_m=60.0),
    # turns=2 in wind: loiterpath.fly follows the loiter for turns x 2 pi R / V x 1.1 after the
    # capture, a calm-air time; circling in wind takes longer, and with 1 turn the recording can end
    # before the checker's one full turn (reported as a bug in fly.py)
    Scenario("wind-6ms-cw", (-1000.0, -600.0), heading_deg=90.0, radius_m=150.0, direction="cw",
             wind_en=(-6.0, 0.0), turns=2),
    Scenario("wind-5ms-either-near", (0.0, 280.0), hold_radius_m=80.0, radius_m=150.0,
             wind_en=(3.0, -4.0), where="near", turns=2),
]
