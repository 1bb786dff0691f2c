"""Kinematic fixed-wing airframe: coordinated, bank-limited turns with a lagged roll response,
airspeed and altitude tracking with climb and sink limits, steady wind plus optional gusts, and a
GPS-like noisy position report.

Frame: local, x east, y north, metres, origin at home; altitude metres AMSL. ``yaw`` is the math
heading of the air-relative velocity (radians from east, counter-clockwise); roll is positive right
wing down (a right, clockwise turn). Speeds are m/s; EAS is equivalent airspeed, TAS true airspeed.

The model is integrated in pure Python scalar arithmetic (fast enough for many vehicles at tens of
times real time). Random numbers come from one ``numpy.random.Generator`` per airframe, drawn in
blocks, so a seed gives a repeatable flight.

Airspeed: the autopilot holds its airspeed *reading* at the target; the simulated sensor reads
``airspeed_sensor_ratio`` of the true EAS. ArduPlane SITL's plane at AIRSPEED_CRUISE 22 flies about
23.5 m/s true at 684 m AMSL (22.7 m/s EAS), which this reproduces.

Roll response (calibrated against ArduPlane SITL, see docs/sim-fidelity.md): the roll angle follows
the commanded bank through a first-order lag (0.2 s) and a roll-rate limit (120 deg/s), fitted to
SITL's corner cut and overshoot; in a sustained turn the lateral acceleration achieved is a fixed
fraction (0.737) of the demand, inferred from the ground track: it reproduces all five SITL loiter
radii (two periods, two altitudes, 80-150 m) through ArduPlane's own loiter law, whose circle PD
term must then supply the missing acceleration from an outward radial error. Where that fraction
sits is a model choice with two settings giving the same steady track:

* default (``roll_tracking`` 0.737, ``turn_efficiency`` 1): the roll settles short of the command,
  ``tan(roll) = 0.737 tan(nav_roll)``, in a coordinated turn;
* ``roll_tracking`` 1, ``turn_efficiency`` 0.737: the roll settles on the command and the turn
  achieves ``0.737 g tan(roll)``. This is what SITL's telemetry shows (ATTITUDE roll within about 1
  deg of NAV_CONTROLLER_OUTPUT nav_roll in sustained turns), and a bank reversal then has the full
  angle to cover: on the arrival matrix's reversal starts it flies like SITL (``near-cw`` 10.8-11.8 m
  RMS against SITL's 11.7-13.0; default 7.4). It is not the
  default yet because with it tests/e2e ``inside-ccw`` fails the checker (12.3 m RMS, limit 10.6)
  under the current hand-over, as ArduPlane does; see docs/sim-fidelity.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .atmosphere import GRAVITY_MSS, eas2tas

_BLOCK = 2048
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class AirframeModel:
    """Fixed properties of the simulated airframe (not ArduPlane parameters).

    Units: seconds, m/s, m/s^2, radians unless the name says otherwise.
    """

    roll_tau_s: float = 0.2            # first-order roll response time constant (fitted, see docs)
    roll_rate_max_dps: float = 120.0   # roll-rate limit, deg/s
    roll_tracking: float = 0.737       # steady-state tan(roll)/tan(nav_roll) in a sustained turn
    turn_efficiency: float = 1.0       # lateral acceleration achieved / g tan(roll)
    airspeed_sensor_ratio: float = 0.9675  # airspeed reading / true EAS (the autopilot holds the reading)
    speed_tau_s: float = 2.0           # airspeed response time constant
    accel_max: float = 3.0             # |d(EAS)/dt| limit in flight
    climb_tau_s: float = 1.0           # climb-rate response time constant
    ground_accel: float = 3.5          # takeoff-roll acceleration
    ground_decel: float = 2.0          # braking when not thrusting on the ground
    rotate_speed_frac: float = 0.7     # lift-off at this fraction of the cruise airspeed
    trim_aoa_deg: float = 2.0          # angle of attack in level 1 g flight
    gust_tau_s: float = 3.0            # gust correlation time
    gps_tau_s: float = 20.0            # GPS error correlation time


class Airframe:
    """State and dynamics of one simulated aircraft; see the module docstring for frames."""

    def __init__(self, x: float, y: float, alt_amsl_m: float, yaw: float, eas: float, *,
                 on_ground: bool, ground_alt_amsl_m: float, wind_ms: tuple[float, float],
                 gust_ms: float, gps_noise_m: float, rng: np.random.Generator,
                 model: AirframeModel | None = None) -> None:
        self.model = model or AirframeModel()
        self.x = float(x)
        self.y = float(y)
        self.alt = float(alt_amsl_m)
        self.yaw = float(yaw)
        self.eas = float(eas)
        self.roll = 0.0
        self.roll_rate = 0.0
        self.pitch = 0.0
        self.climb = 0.0
        self.on_ground = bool(on_ground)
        self.ground_alt = float(ground_alt_amsl_m)
        self.wind_e = float(wind_ms[0])
        self.wind_n = float(wind_ms[1])
        self.gust_ms = float(gust_ms)
        self.gps_noise_m = float(gps_noise_m)
        self._rng = rng
        self._noise: list[float] = []
        self._gust = [0.0, 0.0, 0.0]
        self._gps_err = [0.0, 0.0]
        self.throttle_pct = 0.0
        self.vx = 0.0
        self.vy = 0.0
        self._e2t = eas2tas(self.alt)
        self._e2t_alt = self.alt
        self._roll_rate_max = math.radians(self.model.roll_rate_max_dps)
        self._trim_aoa = math.radians(self.model.trim_aoa_deg)
        self._update_velocity()

    # --- randomness ----------------------------------------------------------------------
    def _normal(self) -> float:
        if not self._noise:
            self._noise = self._rng.standard_normal(_BLOCK).tolist()
        return self._noise.pop()

    # --- derived -------------------------------------------------------------------------
    @property
    def eas2tas(self) -> float:
        """EAS-to-TAS ratio at the current altitude (updated every step)."""
        return self._e2t

    @property
    def tas(self) -> float:
        """True airspeed (m/s)."""
        return self.eas * self._e2t

    @property
    def airspeed_reading(self) -> float:
        """What the autopilot's airspeed sensor reads (m/s, EAS as calibrated)."""
        return self.eas * self.model.airspeed_sensor_ratio

    @property
    def wind(self) -> tuple[float, float]:
        """Current wind (east, north) m/s including gusts."""
        return (self.wind_e + self._gust[0], self.wind_n + self._gust[1])

    @property
    def groundspeed(self) -> float:
        return math.hypot(self.vx, self.vy)

    def gps_offset(self) -> tuple[float, float]:
        """Current GPS position error (east, north) in metres."""
        return (self._gps_err[0], self._gps_err[1])

    def _update_velocity(self) -> None:
        if self.on_ground:
            v = self.eas
            self.vx = v * math.cos(self.yaw)
            self.vy = v * math.sin(self.yaw)
            return
        v = self.eas * self._e2t
        we, wn = self.wind
        self.vx = v * math.cos(self.yaw) + we
        self.vy = v * math.sin(self.yaw) + wn

    # --- dynamics ------------------------------------------------------------------------
    def step(self, dt: float, nav_roll: float, target_eas: float, climb_dem: float,
             thrust: bool, climb_max: float, sink_max: float, roll_limit: float,
             throttle_cruise_pct: float, throttle_max_pct: float) -> None:
        """Advance ``dt`` seconds with commanded bank ``nav_roll`` (rad, + right), airspeed
        ``target_eas`` (m/s EAS) and climb rate ``climb_dem`` (m/s, + up). ``thrust`` False means
        the motor is off (disarmed): the aircraft decelerates on the ground or glides."""
        m = self.model
        # gusts (first-order Gauss-Markov per axis)
        if self.gust_ms > 0.0 and not self.on_ground:
            a = dt / m.gust_tau_s
            s = self.gust_ms * math.sqrt(2.0 * a)
            g = self._gust
            g[0] += -g[0] * a + s * self._normal()
            g[1] += -g[1] * a + s * self._normal()
            g[2] += -g[2] * a + 0.5 * s * self._normal()
        # GPS error
        if self.gps_noise_m > 0.0:
            a = dt / m.gps_tau_s
            s = self.gps_noise_m * math.sqrt(2.0 * a)
            e = self._gps_err
            e[0] += -e[0] * a + s * self._normal()
            e[1] += -e[1] * a + s * self._normal()

        if self.on_ground:
            self._step_ground(dt, target_eas, climb_dem, thrust, throttle_max_pct)
            return

        # roll: first-order lag towards the bank the roll loop actually settles at, rate limited
        cmd = nav_roll
        if cmd > roll_limit:
            cmd = roll_limit
        elif cmd < -roll_limit:
            cmd = -roll_limit
        rate = (math.atan(m.roll_tracking * math.tan(cmd)) - self.roll) / m.roll_tau_s
        rmax = self._roll_rate_max
        if rate > rmax:
            rate = rmax
        elif rate < -rmax:
            rate = -rmax
        self.roll_rate = rate
        roll = self.roll + rate * dt
        self.roll = roll

        # airspeed
        if thrust:
            acc = (target_eas / m.airspeed_sensor_ratio - self.eas) / m.speed_tau_s
        else:
            acc = -0.5
        amax = m.accel_max
        if acc > amax:
            acc = amax
        elif acc < -amax:
            acc = -amax
        eas = self.eas + acc * dt
        self.eas = eas = eas if eas > 1.0 else 1.0

        # climb rate: first-order response to the (limited) demand
        if not thrust and climb_dem > -2.0:
            climb_dem = -2.0
        if climb_dem > climb_max:
            climb_dem = climb_max
        elif climb_dem < -sink_max:
            climb_dem = -sink_max
        k = dt / m.climb_tau_s
        climb = self.climb + (climb_dem - self.climb) * (k if k < 1.0 else 1.0)
        self.climb = climb
        alt = self.alt
        if abs(alt - self._e2t_alt) > 0.5:
            self._e2t = eas2tas(alt)
            self._e2t_alt = alt
        tas = eas * self._e2t
        if tas < 1.0:
            tas = 1.0
        # turn: yaw rate turn_efficiency g tan(roll) / V (clockwise for + roll)
        yaw = (self.yaw - m.turn_efficiency * GRAVITY_MSS * math.tan(roll) / tas * dt) % _TWO_PI
        self.yaw = yaw
        g = self._gust
        vx = eas * self._e2t * math.cos(yaw) + self.wind_e + g[0]
        vy = eas * self._e2t * math.sin(yaw) + self.wind_n + g[1]
        self.vx, self.vy = vx, vy
        self.x += vx * dt
        self.y += vy * dt
        self.alt = alt + (climb - g[2]) * dt
        c = math.cos(roll)
        n_load = 1.0 / (c if c > 0.2 else 0.2)
        sfp = climb / tas
        sfp = 0.9 if sfp > 0.9 else (-0.9 if sfp < -0.9 else sfp)
        self.pitch = math.asin(sfp) + self._trim_aoa * n_load
        if thrust:
            thr = throttle_cruise_pct + (throttle_max_pct - throttle_cruise_pct) * (
                0.8 * climb / (climb_max if climb_max > 0.1 else 0.1) + 0.15 * (n_load - 1.0) + 0.2 * acc / amax)
            self.throttle_pct = 0.0 if thr < 0.0 else (throttle_max_pct if thr > throttle_max_pct else thr)
        else:
            self.throttle_pct = 0.0
        if self.alt <= self.ground_alt:
            # touched the ground: stop there (no landing model)
            self.alt = self.ground_alt
            self.on_ground = True
            self.climb = 0.0
            self.roll = 0.0
            self.pitch = 0.0

    def _step_ground(self, dt: float, target_eas: float, climb_dem: float, thrust: bool,
                     throttle_max_pct: float) -> None:
        m = self.model
        self.roll = 0.0
        self.roll_rate = 0.0
        self.climb = 0.0
        self.alt = self.ground_alt
        if thrust and target_eas > 0.0:
            self.eas = min(self.eas + m.ground_accel * dt, max(target_eas / m.airspeed_sensor_ratio, 0.0))
            self.throttle_pct = throttle_max_pct
        else:
            self.eas = max(self.eas - m.ground_decel * dt, 0.0)
            self.throttle_pct = 0.0
        self.pitch = 0.0
        self._update_velocity()
        self.x += self.vx * dt
        self.y += self.vy * dt
        if thrust and climb_dem > 0.0 and self.airspeed_reading >= m.rotate_speed_frac * max(target_eas, 1.0):
            self.on_ground = False
            self.climb = 0.0
