"""L1 nonlinear guidance (Park, Deyst and How, 2004) as ArduPlane uses it, in the local frame.

Frame: x east, y north, metres; velocities m/s. Angles that ArduPlane reports (bearings) are compass
degrees (from north, clockwise). The lateral acceleration demand is positive for a turn to the right
(clockwise seen from above), like ArduPlane's roll sign; loiter ``direction`` is +1 clockwise, -1
counter-clockwise.

Behaviour reproduced (learned from ArduPilot's AP_L1_Control; written here from the algorithm):

* the L1 distance is ``damping * period * groundspeed / pi``; the L1 gain ``4 * damping^2``;
* waypoint tracking: an L1 reference point on the track with the capture angle limited to 45 deg,
  a small cross-track integrator (``NAVL1_XTRACK_I``) active near the track, flying back to the
  previous waypoint when far behind it (more than 135 deg off the track from it) and to the next one
  once 3 s past it;
* loiter: an L1 capture towards the centre blended with a circle-tracking PD loop (natural frequency
  ``2*pi/period``) plus the centripetal term; the capture is flown only outside the circle and only
  while it asks for less turn (in the loiter direction) than the circle law, so the switch is
  seamless; "on the circle" (:attr:`L1Controller.reached_loiter_target`) is when the circle law is in
  charge;
* the loiter radius is scaled with EAS2TAS^2 unless ``NAVL1_LIM_BANK`` sets a sea-level bank limit;
* indecision prevention when the target is almost straight behind.
"""

from __future__ import annotations

import math

GRAVITY_MSS = 9.80665
_HALF_PI = 0.5 * math.pi


def wrap_pi(a: float) -> float:
    """Wrap an angle in radians to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def wrap_180(a: float) -> float:
    """Wrap an angle in degrees to [-180, 180)."""
    return (a + 180.0) % 360.0 - 180.0


def compass_bearing_deg(dx: float, dy: float) -> float:
    """Compass bearing (deg from north, clockwise, [0, 360)) of the local vector (dx east, dy north)."""
    return math.degrees(math.atan2(dx, dy)) % 360.0


class L1Controller:
    """ArduPlane's L1 guidance: call one ``update_*`` per navigation cycle, then read the outputs.

    Outputs (after an update): :attr:`lat_acc_dem` (m/s^2, + right), :attr:`nav_bearing_deg` and
    :attr:`target_bearing_deg` (compass), :attr:`crosstrack_m` (m; waypoint: + left of track, as
    ArduPlane's sign; loiter: distance outside the circle), :attr:`bearing_error_deg`,
    :attr:`l1_dist_m`, :attr:`reached_loiter_target`.
    """

    def __init__(self) -> None:
        self.lat_acc_dem = 0.0
        self.nav_bearing_deg = 0.0
        self.target_bearing_deg = 0.0
        self.crosstrack_m = 0.0
        self.bearing_error_deg = 0.0
        self.l1_dist_m = 0.0
        self.reached_loiter_target = False
        self._last_nu = 0.0
        self._xtrack_i = 0.0
        self._xtrack_i_gain_prev = -1.0
        self._last_wp_time_s = -1.0e9
        self._last_loiter_key: tuple | None = None
        self._last_loiter_time_s = -1.0e9

    # --- helpers -------------------------------------------------------------------------
    @staticmethod
    def loiter_radius(radius_m: float, eas2tas: float, lim_bank_deg: float, target_airspeed_eas: float) -> float:
        """Radius (m) the controller actually tracks for a commanded ``radius_m``.

        Scaled by EAS2TAS^2 (true airspeed at altitude) unless ``NAVL1_LIM_BANK`` > 0, in which case
        the larger of the commanded radius and the radius that bank limit allows at altitude.
        """
        radius_m = abs(radius_m)
        bank = min(max(lim_bank_deg, 0.0), 89.0)
        e2 = eas2tas * eas2tas
        lat_acc_sl = math.tan(math.radians(bank)) * GRAVITY_MSS
        if bank == 0.0 or target_airspeed_eas <= 0.0 or lat_acc_sl == 0.0:
            return radius_m * e2
        sea_level_radius = target_airspeed_eas * target_airspeed_eas / lat_acc_sl
        if sea_level_radius > radius_m:
            return radius_m * e2
        return max(sea_level_radius * e2, radius_m)

    def turn_distance(self, wp_radius_m: float, eas2tas: float, turn_angle_deg: float | None = None) -> float:
        """Waypoint acceptance distance (m): min(WP_RADIUS * EAS2TAS^2, L1 distance), reduced
        linearly with the turn angle below 90 deg (so straight-ahead legs are not cut short)."""
        d90 = min(wp_radius_m * eas2tas * eas2tas, self.l1_dist_m)
        if turn_angle_deg is None:
            return d90
        a = abs(turn_angle_deg)
        if a >= 90.0:
            return d90
        return d90 * a / 90.0

    def _prevent_indecision(self, nu: float, yaw_compass_deg: float) -> float:
        limit = 0.9 * math.pi
        if (abs(nu) > limit and abs(self._last_nu) > limit
                and abs(wrap_180(self.target_bearing_deg - yaw_compass_deg)) > 120.0
                and nu * self._last_nu < 0.0):
            return self._last_nu
        return nu

    # --- waypoint ------------------------------------------------------------------------
    def update_waypoint(self, time_s: float, ax: float, ay: float, bx: float, by: float,
                        px: float, py: float, vx: float, vy: float, yaw: float,
                        period_s: float, damping: float, xtrack_i_gain: float, dist_min_m: float = 0.0) -> None:
        """Track the line from A (``ax``, ``ay``) to B (``bx``, ``by``) from position P with ground
        velocity (``vx``, ``vy``) and math yaw ``yaw`` (rad); times in s, distances in m."""
        dt = time_s - self._last_wp_time_s
        if dt > 1.0:
            self._xtrack_i = 0.0
        dt = min(max(dt, 0.0), 0.1)
        self._last_wp_time_s = time_s
        k_l1 = 4.0 * damping * damping
        yaw_compass = math.degrees(_HALF_PI - yaw) % 360.0
        self.target_bearing_deg = compass_bearing_deg(bx - px, by - py)

        gs = math.hypot(vx, vy)
        moving_forwards = gs > 0.0 and abs(wrap_pi(math.atan2(vy, vx) - yaw)) < _HALF_PI
        if gs < 0.1 or not moving_forwards:
            gs = 0.1
            vx, vy = gs * math.cos(yaw), gs * math.sin(yaw)

        l1 = max(damping * period_s * gs / math.pi, dist_min_m)
        self.l1_dist_m = l1

        abx, aby = bx - ax, by - ay
        ab_len = math.hypot(abx, aby)
        if ab_len < 1.0e-6:
            abx, aby = bx - px, by - py
            if math.hypot(abx, aby) < 1.0e-6:
                abx, aby = math.cos(yaw), math.sin(yaw)
        n = math.hypot(abx, aby)
        ux, uy = abx / n, aby / n

        apx, apy = px - ax, py - ay
        # + when the aircraft is left of the track (ArduPlane's sign for its reported cross-track)
        xtrack = ux * apy - uy * apx
        self.crosstrack_m = xtrack
        a_dist = math.hypot(apx, apy)
        along = apx * ux + apy * uy

        if a_dist > l1 and along / max(a_dist, 1.0) < -0.7071:
            # far behind A: fly to A
            rx, ry = -apx / a_dist, -apy / a_dist
            nu = self._nu_towards(rx, ry, vx, vy)
            self.nav_bearing_deg = compass_bearing_deg(rx, ry)
        elif along > ab_len + gs * 3.0:
            # 3 s past B: fly back to B
            bpx, bpy = px - bx, py - by
            d = max(math.hypot(bpx, bpy), 1.0e-9)
            rx, ry = -bpx / d, -bpy / d
            nu = self._nu_towards(rx, ry, vx, vy)
            self.nav_bearing_deg = compass_bearing_deg(rx, ry)
        else:
            # angle to turn (clockwise +) from the velocity onto the track direction
            nu2 = math.atan2(vy * ux - vx * uy, vx * ux + vy * uy)
            # angle to the L1 point, + when the track is to the right (we are left of it)
            s1 = min(max(xtrack / max(l1, 0.1), -0.7071), 0.7071)
            nu1 = math.asin(s1)
            if xtrack_i_gain <= 0.0 or xtrack_i_gain != self._xtrack_i_gain_prev:
                self._xtrack_i = 0.0
                self._xtrack_i_gain_prev = xtrack_i_gain
            elif abs(nu1) < math.radians(5.0):
                self._xtrack_i = min(max(self._xtrack_i + nu1 * xtrack_i_gain * dt, -0.1), 0.1)
            nu1 += self._xtrack_i
            nu = nu1 + nu2
            # track direction turned by nu1 towards the track (clockwise positive)
            track_bearing = math.degrees(math.atan2(ux, uy))
            self.nav_bearing_deg = (track_bearing + math.degrees(nu1)) % 360.0

        nu = self._prevent_indecision(nu, yaw_compass)
        self._last_nu = nu
        nu = min(max(nu, -_HALF_PI), _HALF_PI)
        self.lat_acc_dem = k_l1 * gs * gs / l1 * math.sin(nu)
        self.reached_loiter_target = False
        self._last_loiter_key = None
        self.bearing_error_deg = math.degrees(nu)

    @staticmethod
    def _nu_towards(rx: float, ry: float, vx: float, vy: float) -> float:
        """Angle (rad) to turn clockwise from the velocity to the unit direction (rx, ry)."""
        return math.atan2(vy * rx - vx * ry, vx * rx + vy * ry)

    # --- loiter --------------------------------------------------------------------------
    def update_loiter(self, time_s: float, cx: float, cy: float, radius_m: float, direction: int,
                      px: float, py: float, vx: float, vy: float, yaw: float,
                      period_s: float, damping: float, eas2tas: float, lim_bank_deg: float,
                      target_airspeed_eas: float, scale_radius: bool = True) -> None:
        """Loiter about the centre (``cx``, ``cy``) with commanded ``radius_m`` (m, unscaled) in
        ``direction`` (+1 clockwise, -1 counter-clockwise)."""
        radius_cmd = radius_m
        radius = (self.loiter_radius(radius_m, eas2tas, lim_bank_deg, target_airspeed_eas)
                  if scale_radius else abs(radius_m))
        omega = 2.0 * math.pi / period_s
        kx = omega * omega
        kv = 2.0 * damping * omega
        k_l1 = 4.0 * damping * damping
        yaw_compass = math.degrees(_HALF_PI - yaw) % 360.0

        gs = max(math.hypot(vx, vy), 1.0)
        self.target_bearing_deg = compass_bearing_deg(cx - px, cy - py)
        l1 = damping * period_s * gs / math.pi
        self.l1_dist_m = l1

        apx, apy = px - cx, py - cy  # centre -> aircraft
        dist = math.hypot(apx, apy)
        if dist > 0.1:
            ux, uy = apx / dist, apy / dist
        else:
            v = math.hypot(vx, vy)
            if v < 0.1:
                ux, uy = math.cos(yaw), math.sin(yaw)
            else:
                ux, uy = vx / v, vy / v

        # velocity across the inbound radial (+ = clockwise motion about the centre) and along it
        xvel_cap = uy * vx - ux * vy
        lvel_cap = -(vx * ux + vy * uy)
        nu = math.atan2(xvel_cap, lvel_cap)
        nu = self._prevent_indecision(nu, yaw_compass)
        self._last_nu = nu
        nu = min(max(nu, -_HALF_PI), _HALF_PI)
        acc_cap = k_l1 * gs * gs / l1 * math.sin(nu)

        rad_vel_out = -lvel_cap
        rad_err = dist - radius
        self.crosstrack_m = rad_err
        acc_pd = rad_err * kx + rad_vel_out * kv
        vel_tangent = xvel_cap * direction
        if lvel_cap < 0.0 and vel_tangent < 0.0:
            # flying outbound and the wrong way round: don't let the PD turn us the wrong way
            acc_pd = max(acc_pd, 0.0)
        acc_ctr = vel_tangent * vel_tangent / max(0.5 * radius, radius + rad_err)
        acc_circ = direction * (acc_pd + acc_ctr)

        key = (cx, cy, radius_cmd, direction)
        if rad_err > 0.0 and direction * acc_cap < direction * acc_circ:
            self.lat_acc_dem = acc_cap
            keep = (self.reached_loiter_target and self._last_loiter_key == key
                    and time_s - self._last_loiter_time_s < 0.2)
            if keep:
                self._last_loiter_time_s = time_s
            else:
                self.reached_loiter_target = False
            self.bearing_error_deg = math.degrees(nu)
        else:
            self.lat_acc_dem = acc_circ
            self.reached_loiter_target = True
            self._last_loiter_time_s = time_s
            self.bearing_error_deg = 0.0
        self.nav_bearing_deg = compass_bearing_deg(-ux, -uy)
        self._last_loiter_key = key

    # --- heading hold / level -------------------------------------------------------------
    def update_heading_hold(self, heading_compass_deg: float, vx: float, vy: float, yaw: float,
                            period_s: float) -> None:
        """Hold a compass heading (deg), as used during takeoff."""
        omega_a = math.sqrt(2.0) * math.pi / period_s
        self.target_bearing_deg = heading_compass_deg % 360.0
        self.nav_bearing_deg = self.target_bearing_deg
        yaw_compass = math.degrees(_HALF_PI - yaw) % 360.0
        nu = math.radians(wrap_180(heading_compass_deg - yaw_compass))
        gs = math.hypot(vx, vy)
        self.l1_dist_m = gs / omega_a
        self.reached_loiter_target = False
        self._last_loiter_key = None
        self.crosstrack_m = 0.0
        self.bearing_error_deg = math.degrees(nu)
        nu = min(max(nu, -_HALF_PI), _HALF_PI)
        self.lat_acc_dem = 2.0 * math.sin(nu) * gs * omega_a

    def update_level_flight(self, yaw: float) -> None:
        """Wings level on the current heading."""
        self.target_bearing_deg = math.degrees(_HALF_PI - yaw) % 360.0
        self.nav_bearing_deg = self.target_bearing_deg
        self.bearing_error_deg = 0.0
        self.crosstrack_m = 0.0
        self.reached_loiter_target = False
        self._last_loiter_key = None
        self.lat_acc_dem = 0.0

    def nav_roll_rad(self, pitch_rad: float) -> float:
        """Bank angle (rad, + right) for the lateral acceleration demand in a balanced turn."""
        p = min(max(pitch_rad, -math.radians(60.0)), math.radians(60.0))
        r = math.atan(self.lat_acc_dem / (GRAVITY_MSS * math.cos(p)))
        return min(max(r, -_HALF_PI), _HALF_PI)


def steady_loiter_radius(radius_cmd_m: float, *, speed_tas_ms: float, eas2tas: float = 1.0,
                         period_s: float = 15.0, damping: float = 0.75, roll_tracking: float = 0.737,
                         roll_limit_deg: float = 65.0, lim_bank_deg: float = 0.0,
                         target_airspeed_eas: float = 22.0) -> float:
    """Radius (m) the simulated aircraft settles on for a commanded loiter radius, in calm air.

    On the circle the loiter law demands ``V^2/R + Kx (R - r_s)`` (``Kx = (2 pi / period)^2``,
    ``r_s`` the EAS2TAS^2-scaled radius) and the airframe achieves ``roll_tracking`` of that lateral
    acceleration (the airframe model's ``turn_efficiency``), which must equal ``V^2 / R``. Two limits make tight circles larger: the capture law
    takes over when it asks for less (at most ``4 pi damping V / period``), and the roll limit.
    """
    v = speed_tas_ms
    k = roll_tracking
    kx = (2.0 * math.pi / period_s) ** 2
    rs = L1Controller.loiter_radius(radius_cmd_m, eas2tas, lim_bank_deg, target_airspeed_eas)
    c = (1.0 - k) * v * v / (k * kx)
    r = 0.5 * (rs + math.sqrt(rs * rs + 4.0 * c))
    r_capture = v * period_s / (4.0 * math.pi * damping * k)
    r_bank = v * v / (k * GRAVITY_MSS * math.tan(math.radians(min(max(roll_limit_deg, 1.0), 89.0))))
    return max(r, r_capture, r_bank)


def loiter_command_for_radius(radius_flown_m: float, *, speed_tas_ms: float, eas2tas: float = 1.0,
                              period_s: float = 15.0, roll_tracking: float = 0.737) -> float:
    """Commanded radius (m, before ArduPilot's whole-metre storage) for which
    :func:`steady_loiter_radius` gives ``radius_flown_m`` (EAS2TAS^2 scaling, no NAVL1_LIM_BANK).
    Below the loop's smallest circle the result is not achievable (check with
    :func:`steady_loiter_radius`)."""
    k = roll_tracking
    kx = (2.0 * math.pi / period_s) ** 2
    c = (1.0 - k) * speed_tas_ms ** 2 / (k * kx)
    return (radius_flown_m - c / radius_flown_m) / (eas2tas * eas2tas)
