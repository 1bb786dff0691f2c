"""The embedded simulated ArduPlane: airframe + L1 navigation + mission execution, no I/O.

:class:`SimVehicle` is what the MAVLink server (``loiterpath.sim.server``) wraps. Positions at the
interface are WGS84 degrees and metres (AMSL or relative to home); internally everything runs in a
local azimuthal-equidistant frame on home (x east, y north, metres). Time is simulated seconds since
boot; :meth:`SimVehicle.step` advances it in fixed 20 ms steps (50 Hz flight model, 10 Hz
navigation, like ArduPlane's scheduler), carrying any remainder to the next call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..geo import LocalFrame
from ..mission.items import MAV_SEVERITY_INFO, MAV_SEVERITY_WARNING, MissionItem
from .airframe import Airframe, AirframeModel
from .navigator import (
    MODE_AUTO,
    MODE_FBWA,
    MODE_NAMES,
    MODE_TAKEOFF,
    Navigator,
    SimEvent,
    make_cmds,
)

__all__ = ["SimVehicle", "SimEvent", "VehicleState", "DEFAULT_PARAMS", "PHYSICS_DT_S", "NAV_DIVIDER"]

PHYSICS_DT_S = 0.02   # 50 Hz flight model
NAV_DIVIDER = 5       # navigation every 5 physics steps (10 Hz)
_TWO_PI = 2.0 * math.pi

#: ArduPlane-named parameters the simulator reads (live), with the SITL plane model's values.
DEFAULT_PARAMS: dict[str, float] = {
    "AIRSPEED_CRUISE": 22.0,     # m/s EAS
    "AIRSPEED_MIN": 9.0,
    "AIRSPEED_MAX": 30.0,
    "ROLL_LIMIT_DEG": 65.0,
    "PTCH_LIM_MAX_DEG": 20.0,
    "PTCH_LIM_MIN_DEG": -25.0,
    "NAVL1_PERIOD": 15.0,        # s
    "NAVL1_DAMPING": 0.75,
    "NAVL1_XTRACK_I": 0.02,
    "NAVL1_LIM_BANK": 0.0,       # deg; 0 = scale loiter radius with EAS2TAS^2
    "WP_RADIUS": 50.0,           # m
    "WP_MAX_RADIUS": 0.0,
    "WP_LOITER_RAD": 80.0,       # m; sign = direction (negative counter-clockwise)
    "RTL_RADIUS": 0.0,
    "RTL_ALTITUDE": 100.0,       # m above home; -1 = keep current altitude
    "TKOFF_ALT": 50.0,
    "TKOFF_DIST": 200.0,
    "TECS_CLMB_MAX": 5.0,        # m/s
    "TECS_SINK_MAX": 5.0,        # m/s
    "TECS_TIME_CONST": 5.0,      # s
    "TRIM_THROTTLE": 45.0,       # %
    "THR_MAX": 100.0,            # %
}


@dataclass(frozen=True)
class VehicleState:
    """A snapshot for telemetry. Angles: roll/pitch radians (+ right wing down / nose up), ``yaw``
    radians from north clockwise in [-pi, pi) (as MAVLink ATTITUDE); ``heading_deg`` the same yaw in
    compass degrees [0, 360). Velocities m/s north/east/down. ``xtrack_m`` is ArduPlane's reported
    cross-track (waypoint legs: + left of track; loiters: distance outside the circle).
    ``gps_lat``/``gps_lon`` carry the GPS-like noise; ``lat``/``lon`` are the true position."""

    time_s: float
    lat: float
    lon: float
    alt_amsl_m: float
    rel_alt_m: float
    vn: float
    ve: float
    vd: float
    roll: float
    pitch: float
    yaw: float
    airspeed_ms: float
    groundspeed_ms: float
    heading_deg: float
    climb_ms: float
    throttle_pct: float
    nav_roll_deg: float
    nav_pitch_deg: float
    nav_bearing_deg: float
    target_bearing_deg: float
    wp_dist_m: float
    xtrack_m: float
    alt_error_m: float
    aspd_error_ms: float
    gps_lat: float
    gps_lon: float
    armed: bool
    mode: int
    current_seq: int
    on_ground: bool
    x_m: float = 0.0   # local east of home (m), for convenience
    y_m: float = 0.0   # local north of home (m)


class SimVehicle:
    """A simulated ArduPlane (see the module docstring).

    ``params`` override :data:`DEFAULT_PARAMS` (ArduPlane names); ``wind_ms`` is the steady wind
    velocity (east, north) m/s; ``gust_ms`` the gust standard deviation (m/s); ``gps_noise_m`` the
    standard deviation of the reported GPS position error (m). ``airborne`` = (lat, lon, rel_alt_m,
    compass_heading_deg) starts armed and flying level at cruise airspeed in FBWA (wings level,
    holding altitude), ready for AUTO; otherwise the aircraft sits disarmed on the ground at home,
    facing north.
    """

    def __init__(self, home_lat: float, home_lon: float, home_alt_amsl_m: float, *,
                 params: Mapping[str, float] | None = None,
                 wind_ms: tuple[float, float] = (0.0, 0.0),
                 gust_ms: float = 0.0, gps_noise_m: float = 0.0, seed: int = 0,
                 airborne: tuple[float, float, float, float] | None = None,
                 model: AirframeModel | None = None) -> None:
        self.home: tuple[float, float, float] = (float(home_lat), float(home_lon), float(home_alt_amsl_m))
        self.frame = LocalFrame(float(home_lat), float(home_lon))
        self._params: dict[str, float] = dict(DEFAULT_PARAMS)
        if params:
            self._params.update({str(k): float(v) for k, v in params.items()})
        self._rng = np.random.default_rng(seed)
        self._ticks = 0
        self._remainder = 0.0
        self._events: list[SimEvent] = []
        home_alt = float(home_alt_amsl_m)
        if airborne is not None:
            lat, lon, rel_alt, hdg = airborne
            x, y = self.frame.to_local(float(lat), float(lon))
            yaw = math.radians(90.0 - float(hdg)) % _TWO_PI
            eas0 = self.params["AIRSPEED_CRUISE"] / (model or AirframeModel()).airspeed_sensor_ratio
            self.ac = Airframe(float(x), float(y), home_alt + float(rel_alt), yaw, eas0,
                               on_ground=False, ground_alt_amsl_m=home_alt, wind_ms=wind_ms, gust_ms=gust_ms,
                               gps_noise_m=gps_noise_m, rng=self._rng, model=model)
        else:
            self.ac = Airframe(0.0, 0.0, home_alt, math.pi / 2.0, 0.0, on_ground=True,
                               ground_alt_amsl_m=home_alt, wind_ms=wind_ms, gust_ms=gust_ms,
                               gps_noise_m=gps_noise_m, rng=self._rng, model=model)
        self.nav = Navigator(self.ac, self.params, home_alt, self._events.append)
        self.nav.mode = MODE_FBWA
        self.nav.target_alt = self.ac.alt
        self.nav.armed = airborne is not None
        self._nav_roll = 0.0
        self._climb_dem = 0.0
        self._thrust_on_ground = False
        self._read_params()
        self._items: list[MissionItem] = []

    # --- properties --------------------------------------------------------------------------
    @property
    def params(self) -> dict[str, float]:
        """Live ArduPlane-named parameters; changes take effect at the next step."""
        return self._params

    @params.setter
    def params(self, value: Mapping[str, float]) -> None:
        self._params = dict(value)
        self.nav.params = self._params

    @property
    def time_s(self) -> float:
        """Simulated time since boot (s)."""
        return self._ticks * PHYSICS_DT_S

    @property
    def current_seq(self) -> int:
        """The mission item being executed (MISSION_CURRENT seq); 0 if there is none."""
        return self.nav.current_seq

    @property
    def mode(self) -> int:
        """ArduPlane custom_mode number."""
        return self.nav.mode

    @property
    def armed(self) -> bool:
        return self.nav.armed

    @property
    def mission_items(self) -> list[MissionItem]:
        """The mission as loaded (item 0 = home placeholder)."""
        return list(self._items)

    # --- commands ----------------------------------------------------------------------------
    def load_mission(self, items: Sequence[MissionItem]) -> None:
        """Replace the mission with ``items`` as stored (``items[0]`` is the home placeholder)."""
        self._items = list(items)
        cmds = make_cmds(self._items, lambda la, lo: self.frame.to_local(la, lo), self.home[2])
        self.nav.load(cmds)

    def set_current(self, seq: int) -> bool:
        """MAV_CMD_DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT: False if ``seq`` is out of range."""
        return self.nav.set_current(int(seq))

    def set_mode(self, mode: int) -> bool:
        """Change flight mode (ArduPlane custom_mode); False for a mode the simulator lacks."""
        ok = self.nav.set_mode(int(mode))
        if not ok:
            self._events.append(SimEvent("text", None, f"Mode change to {mode} refused", MAV_SEVERITY_WARNING))
        return ok

    def arm(self) -> tuple[bool, str]:
        """Arm the motor. Returns (ok, reason when refused)."""
        if self.nav.armed:
            return True, ""
        self.nav.armed = True
        self._events.append(SimEvent("text", None, "Arming motors", MAV_SEVERITY_INFO))
        return True, ""

    def disarm(self) -> tuple[bool, str]:
        """Disarm. Refused while flying (ArduPlane refuses a normal disarm in the air)."""
        if not self.nav.armed:
            return True, ""
        if not self.ac.on_ground:
            return False, "Disarm refused: vehicle is flying"
        self.nav.armed = False
        self._events.append(SimEvent("text", None, "Disarming motors", MAV_SEVERITY_INFO))
        return True, ""

    def set_guided_target(self, lat: float, lon: float, rel_alt_m: float, radius_m: float | None = None) -> None:
        """GUIDED target (as DO_REPOSITION / a guided MISSION_ITEM): loiter there at ``rel_alt_m``
        above home with ``radius_m`` (signed: negative counter-clockwise; None = WP_LOITER_RAD).
        Takes effect at once in GUIDED, otherwise on entering GUIDED."""
        x, y = self.frame.to_local(float(lat), float(lon))
        self.nav.set_guided_target(float(x), float(y), self.home[2] + float(rel_alt_m),
                                   None if radius_m is None else float(radius_m))

    # --- simulation --------------------------------------------------------------------------
    def step(self, dt_s: float) -> list[SimEvent]:
        """Advance ``dt_s`` seconds of sim time (in 20 ms internal steps; a remainder below one
        step is carried to the next call) and return what happened, including the events raised by
        the commands called since the last step (mode changes, arming, set_current...)."""
        if dt_s > 0:
            self._remainder += dt_s
        n = int((self._remainder + 1e-9) / PHYSICS_DT_S)
        self._remainder -= n * PHYSICS_DT_S
        if self._remainder < 0.0:
            self._remainder = 0.0
        for _ in range(n):
            self._tick()
        out = list(self._events)
        self._events.clear()
        return out

    def _read_params(self) -> None:
        """Snapshot the parameters the flight model uses (read live, once per navigation cycle)."""
        p = self._params
        self._roll_limit = math.radians(max(p.get("ROLL_LIMIT_DEG", 65.0), 1.0))
        self._climb_max = max(p.get("TECS_CLMB_MAX", 5.0), 0.1)
        self._sink_max = max(p.get("TECS_SINK_MAX", 5.0), 0.1)
        self._tecs_tc = max(p.get("TECS_TIME_CONST", 5.0), 0.5)
        self._thr_trim = p.get("TRIM_THROTTLE", 45.0)
        self._thr_max = p.get("THR_MAX", 100.0)

    def _tick(self) -> None:
        nav = self.nav
        ac = self.ac
        if self._ticks % NAV_DIVIDER == 0:
            self._read_params()
            nav.navigate(self._ticks * PHYSICS_DT_S)
            self._thrust_on_ground = nav.armed and self._takeoff_wanted()
        roll_limit = self._roll_limit
        if nav.fixed_roll is not None:
            nav_roll = nav.fixed_roll
        elif nav.wings_level or ac.on_ground:
            nav_roll = 0.0
        else:
            nav_roll = nav.l1.nav_roll_rad(ac.pitch)
        if nav_roll > roll_limit:
            nav_roll = roll_limit
        elif nav_roll < -roll_limit:
            nav_roll = -roll_limit
        self._nav_roll = nav_roll
        if nav.climb_override is not None:
            climb_dem = nav.climb_override
        else:
            climb_dem = (nav.target_alt - ac.alt) / self._tecs_tc
        if ac.on_ground:
            thrust = self._thrust_on_ground
            if not thrust:
                climb_dem = 0.0
        else:
            thrust = nav.armed
        self._climb_dem = climb_dem
        ac.step(PHYSICS_DT_S, nav_roll, nav.target_eas, climb_dem, thrust, self._climb_max, self._sink_max,
                roll_limit, self._thr_trim, self._thr_max)
        self._ticks += 1

    def _nav_pitch_rad(self) -> float:
        """TECS-like pitch demand (rad) for the last climb demand, within the pitch limits."""
        p = self._params
        cd = min(max(self._climb_dem, -self._sink_max), self._climb_max)
        sin_fp = min(max(cd / max(self.ac.tas, 1.0), -1.0), 1.0)
        pmax = math.radians(p.get("PTCH_LIM_MAX_DEG", 20.0))
        pmin = math.radians(p.get("PTCH_LIM_MIN_DEG", -25.0))
        return min(max(math.asin(sin_fp), pmin), pmax)

    def _takeoff_wanted(self) -> bool:
        nav = self.nav
        if nav.mode == MODE_TAKEOFF:
            return True
        return nav.mode == MODE_AUTO and nav.in_takeoff

    def run(self, until_s: float, dt_s: float = 0.1) -> list[VehicleState]:
        """Step ``dt_s`` at a time until sim time ``until_s`` (s since boot); the state after each
        step (e.g. for :meth:`loiterpath.check.Track.from_states`)."""
        states = []
        while self.time_s < until_s:
            self.step(dt_s)
            states.append(self.state())
        return states

    # --- telemetry ---------------------------------------------------------------------------
    def state(self) -> VehicleState:
        """A snapshot of the vehicle and its navigation (see :class:`VehicleState`)."""
        ac = self.ac
        nav = self.nav
        lat, lon = self.frame.to_geodetic(ac.x, ac.y)
        ge, gn = ac.gps_offset()
        if ge != 0.0 or gn != 0.0:
            glat, glon = self.frame.to_geodetic(ac.x + ge, ac.y + gn)
        else:
            glat, glon = lat, lon
        yaw_c = (math.pi / 2.0 - ac.yaw + math.pi) % _TWO_PI - math.pi
        hdg = math.degrees(math.pi / 2.0 - ac.yaw) % 360.0
        return VehicleState(
            time_s=self.time_s, lat=float(lat), lon=float(lon), alt_amsl_m=ac.alt,
            rel_alt_m=ac.alt - self.home[2], vn=ac.vy, ve=ac.vx, vd=-ac.climb,
            roll=ac.roll, pitch=ac.pitch, yaw=yaw_c, airspeed_ms=ac.airspeed_reading, groundspeed_ms=ac.groundspeed,
            heading_deg=hdg, climb_ms=ac.climb, throttle_pct=ac.throttle_pct,
            nav_roll_deg=math.degrees(self._nav_roll), nav_pitch_deg=math.degrees(self._nav_pitch_rad()),
            nav_bearing_deg=nav.l1.nav_bearing_deg, target_bearing_deg=nav.l1.target_bearing_deg,
            wp_dist_m=nav.wp_distance, xtrack_m=nav.l1.crosstrack_m,
            alt_error_m=nav.target_alt - ac.alt, aspd_error_ms=nav.target_eas - ac.airspeed_reading,
            gps_lat=float(glat), gps_lon=float(glon), armed=nav.armed, mode=nav.mode,
            current_seq=nav.current_seq, on_ground=ac.on_ground, x_m=ac.x, y_m=ac.y,
        )

    @property
    def mode_name(self) -> str:
        return MODE_NAMES.get(self.nav.mode, str(self.nav.mode))
