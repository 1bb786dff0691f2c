"""What the simulator streams, and the telemetry messages beyond the basic ones, as ArduPlane sends them.

Measured on ArduPlane SITL 4.7 (tests/interop/arduplane_observations.json): on a fresh link every
stream group runs at 1 Hz; the vehicle sends a TIMESYNC request every 10 s; HOME_POSITION and
GPS_GLOBAL_ORIGIN go out when home is (re)set, which a disarmed ArduPlane does every few seconds.
``REQUEST_DATA_STREAM`` sets a whole group's rate (:data:`STREAM_GROUPS`, ArduPlane's grouping);
rate 0 or start 0 stops it. SYS_STATUS's sensor bits are ArduPlane's, by phase (booting,
disarmed, armed on the ground, flying).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

from pymavlink.dialects.v20 import ardupilotmega as mav2

M = mav2
ID = {name: getattr(M, f"MAVLINK_MSG_ID_{name}") for name in (
    "HEARTBEAT", "SYS_STATUS", "SYSTEM_TIME", "GPS_RAW_INT", "NAV_CONTROLLER_OUTPUT", "MISSION_CURRENT",
    "ATTITUDE", "GLOBAL_POSITION_INT", "VFR_HUD", "POWER_STATUS", "MEMINFO", "LOCAL_POSITION_NED",
    "RC_CHANNELS", "SERVO_OUTPUT_RAW", "AHRS", "AHRS2", "WIND", "BATTERY_STATUS", "EKF_STATUS_REPORT",
    "VIBRATION", "RAW_IMU", "SCALED_PRESSURE", "AIRSPEED", "SIMSTATE", "AOA_SSA", "HOME_POSITION",
    "GPS_GLOBAL_ORIGIN", "TIMESYNC", "EXTENDED_SYS_STATE", "AUTOPILOT_VERSION", "POSITION_TARGET_GLOBAL_INT",
    "FLIGHT_INFORMATION", "SCALED_IMU2", "SCALED_IMU3", "SCALED_PRESSURE2", "ESC_TELEMETRY_1_TO_4")}

#: ArduPlane's stream groups (MAV_DATA_STREAM id -> the messages of it the simulator can send).
STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_RAW_SENSORS: (ID["RAW_IMU"], ID["SCALED_IMU2"], ID["SCALED_IMU3"], ID["SCALED_PRESSURE"],
                                    ID["SCALED_PRESSURE2"], ID["AIRSPEED"]),
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (ID["SYS_STATUS"], ID["POWER_STATUS"], ID["MEMINFO"], ID["MISSION_CURRENT"],
                                        ID["GPS_RAW_INT"], ID["NAV_CONTROLLER_OUTPUT"],
                                        ID["POSITION_TARGET_GLOBAL_INT"]),
    M.MAV_DATA_STREAM_POSITION: (ID["GLOBAL_POSITION_INT"], ID["LOCAL_POSITION_NED"]),
    M.MAV_DATA_STREAM_RC_CHANNELS: (ID["SERVO_OUTPUT_RAW"], ID["RC_CHANNELS"]),
    M.MAV_DATA_STREAM_EXTRA1: (ID["ATTITUDE"], ID["SIMSTATE"], ID["AHRS2"], ID["AOA_SSA"], ID["ESC_TELEMETRY_1_TO_4"]),
    M.MAV_DATA_STREAM_EXTRA2: (ID["VFR_HUD"],),
    M.MAV_DATA_STREAM_EXTRA3: (ID["AHRS"], ID["WIND"], ID["SYSTEM_TIME"], ID["BATTERY_STATUS"],
                               ID["EKF_STATUS_REPORT"], ID["VIBRATION"]),
}
#: Every grouped message at ArduPlane's default 1 Hz, plus the heartbeat (sim seconds between sends).
DEFAULT_STREAMS: dict[int, float] = {ID["HEARTBEAT"]: 1.0, **{mid: 1.0 for g in STREAM_GROUPS.values() for mid in g}}
#: Sent without a stream: the vehicle's own TIMESYNC request, and home while it is being (re)set.
TIMESYNC_INTERVAL_S = 10.0
HOME_INTERVAL_DISARMED_S = 6.0
#: What SET_MESSAGE_INTERVAL and REQUEST_MESSAGE accept (ArduPlane: anything it can send).
SENDABLE = frozenset(DEFAULT_STREAMS) | {ID["HOME_POSITION"], ID["GPS_GLOBAL_ORIGIN"], ID["EXTENDED_SYS_STATE"],
                                         ID["AUTOPILOT_VERSION"], ID["FLIGHT_INFORMATION"]}

# SYS_STATUS sensor bits measured on ArduPlane SITL (plane model)
_S = M
_BASE = (_S.MAV_SYS_STATUS_SENSOR_3D_GYRO | _S.MAV_SYS_STATUS_SENSOR_3D_ACCEL | _S.MAV_SYS_STATUS_SENSOR_3D_MAG |
         _S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | _S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE |
         _S.MAV_SYS_STATUS_SENSOR_RC_RECEIVER | _S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | _S.MAV_SYS_STATUS_SENSOR_BATTERY)
_CONTROL_RATE_ATT = _S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | _S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
_CONTROL_NAV = (_S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | _S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL |
                _S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL)
_CONTROLS = _CONTROL_RATE_ATT | _CONTROL_NAV
PRESENT = (_BASE | _S.MAV_SYS_STATUS_SENSOR_GPS | _S.MAV_SYS_STATUS_AHRS | _S.MAV_SYS_STATUS_LOGGING |
           _S.MAV_SYS_STATUS_PREARM_CHECK | _S.MAV_SYS_STATUS_TERRAIN | _CONTROLS)
#: Simulated seconds after boot until GPS is found / pre-arm checks pass (ArduPlane SITL: ~9 s and
#: about 30 s; the simulator is ready sooner, see docs/sim-fidelity.md).
GPS_FOUND_S = 2.0
READY_S = 3.0
BOOT_INITIALISING_S = 1.0

#: ArduPlane's control bits per mode: MANUAL none, ACRO rate, stabilised modes rate + attitude,
#: navigating modes all five.
_MANUAL_MODES = {0}
_STABILISED = {2, 3, 5, 6, 7, 8}


def control_bits(mode: int) -> int:
    if mode in _MANUAL_MODES:
        return 0
    if mode == 4:
        return _S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    if mode in _STABILISED:
        return _CONTROL_RATE_ATT
    return _CONTROLS


def sensor_bits(time_s: float, armed: bool, flying: bool, mode: int) -> tuple[int, int, int]:
    """(present, enabled, health) as ArduPlane reports them."""
    gps = _S.MAV_SYS_STATUS_SENSOR_GPS if time_s >= GPS_FOUND_S else 0
    present = PRESENT if gps else PRESENT & ~_S.MAV_SYS_STATUS_SENSOR_GPS
    enabled = _BASE | gps | _S.MAV_SYS_STATUS_PREARM_CHECK | _S.MAV_SYS_STATUS_TERRAIN
    health = _BASE | gps | _S.MAV_SYS_STATUS_GEOFENCE | _S.MAV_SYS_STATUS_LOGGING
    if armed:
        enabled |= _S.MAV_SYS_STATUS_AHRS | _S.MAV_SYS_STATUS_LOGGING
    if time_s >= READY_S:
        enabled |= _S.MAV_SYS_STATUS_AHRS
        health |= _S.MAV_SYS_STATUS_PREARM_CHECK | _S.MAV_SYS_STATUS_AHRS
    if armed and flying:
        ctl = control_bits(mode)
        enabled |= ctl
        health |= ctl
    return present, enabled, health


@dataclass
class Battery:
    """A 3S battery like SITL's: 12.6 V at rest, sagging with current; ``BATT_CAPACITY`` mAh."""

    capacity_mah: float = 3300.0
    consumed_mah: float = 0.0
    consumed_wh: float = 0.0
    current_a: float = 0.0

    def step(self, dt_s: float, throttle_pct: float, armed: bool) -> None:
        # SITL's plane draws ~30 A at cruise throttle (measured 30.7 A flying)
        self.current_a = max(0.0, throttle_pct) * 0.6 if armed else 0.0
        self.consumed_mah += self.current_a * dt_s / 3.6
        self.consumed_wh += self.current_a * self.voltage_v * dt_s / 3600.0

    @property
    def voltage_v(self) -> float:
        return max(9.0, 12.6 - 0.018 * self.current_a - 1.2 * self.consumed_mah / max(self.capacity_mah, 1.0))

    @property
    def remaining_pct(self) -> int:
        return int(max(0.0, min(99.0, 99.0 * (1.0 - self.consumed_mah / max(self.capacity_mah, 1.0)))))


def _i(v: float, lo: int, hi: int) -> int:
    if v is None or not math.isfinite(v):
        return 0
    return int(max(lo, min(hi, round(v))))


def _pwm(x: float) -> int:
    """-1..1 -> 1100..1900 us"""
    return _i(1500 + 400 * max(-1.0, min(1.0, x)), 900, 2100)


def build(server: Any, mid: int) -> Optional[Any]:
    """The message ``mid`` as the simulator sends it now (None if it does not send it in this state)."""
    v = server.vehicle
    s = server._state()
    tb = server._time_boot_ms()
    tus = int(server.sim_time_s * 1e6)
    i32 = (-2**31, 2**31 - 1)
    if mid == ID["POWER_STATUS"]:
        return M.MAVLink_power_status_message(5000, 0, M.MAV_POWER_STATUS_USB_CONNECTED)
    if mid == ID["MEMINFO"]:
        return M.MAVLink_meminfo_message(0, 65535, 131072)
    if mid == ID["LOCAL_POSITION_NED"]:
        return M.MAVLink_local_position_ned_message(tb, float(s.y_m), float(s.x_m), float(-s.rel_alt_m),
                                                    float(s.vn), float(s.ve), float(s.vd))
    if mid == ID["RC_CHANNELS"]:
        # SITL's simulated receiver: sticks centred, throttle low
        return M.MAVLink_rc_channels_message(tb, 16, 1500, 1500, 1000, 1500, *([1500] * 4), *([0] * 10), 0)
    if mid == ID["SERVO_OUTPUT_RAW"]:
        roll_lim = math.radians(65.0)
        thr = 1000 + _i(10 * s.throttle_pct, 0, 1000) if s.armed else 1000
        return M.MAVLink_servo_output_raw_message(tus & 0xFFFFFFFF, 0, _pwm(s.roll / roll_lim), _pwm(-s.pitch / 0.5),
                                                  thr, 1500, 0, 0, 0, 0, *([0] * 8))
    if mid == ID["AHRS"]:
        return M.MAVLink_ahrs_message(0.0, 0.0, 0.0, 0.0, 0.0, 0.01, 0.01)
    if mid == ID["AHRS2"]:
        return M.MAVLink_ahrs2_message(float(s.roll), float(s.pitch), float(s.yaw), float(s.alt_amsl_m),
                                       _i(s.lat * 1e7, *i32), _i(s.lon * 1e7, *i32))
    if mid == ID["SIMSTATE"]:
        return M.MAVLink_simstate_message(float(s.roll), float(s.pitch), float(s.yaw), 0.0, 0.0, -9.81, 0.0, 0.0, 0.0,
                                          _i(s.lat * 1e7, *i32), _i(s.lon * 1e7, *i32))
    if mid == ID["WIND"]:
        we, wn = _wind(v)
        speed = math.hypot(we, wn)
        # the direction the wind comes FROM, degrees (ArduPilot: -180..180)
        frm = (math.degrees(math.atan2(-we, -wn)) + 180.0) % 360.0 - 180.0 if speed > 0 else 0.0
        return M.MAVLink_wind_message(float(frm), float(speed), 0.0)
    if mid == ID["BATTERY_STATUS"]:
        b = server.battery
        cells = [_i(b.voltage_v * 1000, 0, 65534)] + [65535] * 9
        return M.MAVLink_battery_status_message(0, M.MAV_BATTERY_FUNCTION_UNKNOWN, M.MAV_BATTERY_TYPE_UNKNOWN, 32767,
                                                cells, _i(b.current_a * 100, -1, 32767), _i(b.consumed_mah, 0, 2**31 - 1),
                                                _i(b.consumed_wh * 36, 0, 2**31 - 1), b.remaining_pct, 0,
                                                M.MAV_BATTERY_CHARGE_STATE_OK, [0] * 4, 0, 0)
    if mid == ID["EKF_STATUS_REPORT"]:
        flags = (M.EKF_ATTITUDE | M.EKF_VELOCITY_HORIZ | M.EKF_VELOCITY_VERT | M.EKF_POS_HORIZ_REL |
                 M.EKF_POS_HORIZ_ABS | M.EKF_POS_VERT_ABS | M.EKF_PRED_POS_HORIZ_REL | M.EKF_PRED_POS_HORIZ_ABS)
        if server.sim_time_s < GPS_FOUND_S:
            flags = M.EKF_ATTITUDE | M.EKF_VELOCITY_VERT | M.EKF_POS_VERT_ABS | M.EKF_CONST_POS_MODE
        return M.MAVLink_ekf_status_report_message(flags, 0.02, 0.01, 0.01, 0.02, 0.0, 0.0)
    if mid == ID["VIBRATION"]:
        return M.MAVLink_vibration_message(tus, 0.01, 0.01, 0.01, 0, 0, 0)
    if mid == ID["RAW_IMU"]:
        return M.MAVLink_raw_imu_message(tus, 0, 0, -1000, 0, 0, 0, 200, 0, 400, 0, 4500)
    if mid in (ID["SCALED_IMU2"], ID["SCALED_IMU3"]):
        cls = M.MAVLink_scaled_imu2_message if mid == ID["SCALED_IMU2"] else M.MAVLink_scaled_imu3_message
        return cls(tb, 0, 0, -1000, 0, 0, 0, 200, 0, 400, 4500)
    if mid == ID["SCALED_PRESSURE2"]:
        p_hpa = 1013.25 * (1.0 - 2.25577e-5 * s.alt_amsl_m) ** 5.25588
        return M.MAVLink_scaled_pressure2_message(tb, float(p_hpa), 0.0, 3100, 0)
    if mid == ID["ESC_TELEMETRY_1_TO_4"]:
        rpm = _i(80 * s.throttle_pct, 0, 65535) if s.armed else 0
        b = server.battery
        return M.MAVLink_esc_telemetry_1_to_4_message([0] * 4, [_i(b.voltage_v * 100, 0, 65535), 0, 0, 0],
                                                      [_i(b.current_a * 100, 0, 65535), 0, 0, 0],
                                                      [_i(b.consumed_mah, 0, 65535), 0, 0, 0], [rpm, 0, 0, 0],
                                                      [0] * 4)
    if mid == ID["SCALED_PRESSURE"]:
        p_hpa = 1013.25 * (1.0 - 2.25577e-5 * s.alt_amsl_m) ** 5.25588
        q_hpa = 0.5 * 1.225 * s.airspeed_ms ** 2 / 100.0
        return M.MAVLink_scaled_pressure_message(tb, float(p_hpa), float(q_hpa), 3100, 3100)
    if mid == ID["AIRSPEED"]:
        return M.MAVLink_airspeed_message(0, float(s.airspeed_ms), 3100, float(0.5 * 1.225 * s.airspeed_ms ** 2), 0)
    if mid == ID["AOA_SSA"]:
        return M.MAVLink_aoa_ssa_message(tus, 0.0, 0.0)
    if mid == ID["GPS_GLOBAL_ORIGIN"]:
        lat, lon, alt = v.home
        return M.MAVLink_gps_global_origin_message(_i(lat * 1e7, *i32), _i(lon * 1e7, *i32), _i(alt * 1000, *i32), tus)
    if mid == ID["EXTENDED_SYS_STATE"]:
        landed = M.MAV_LANDED_STATE_ON_GROUND if s.on_ground else M.MAV_LANDED_STATE_IN_AIR
        return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, landed)
    if mid == ID["FLIGHT_INFORMATION"]:
        return M.MAVLink_flight_information_message(tb, 0, 0, 0, 0)
    if mid == ID["POSITION_TARGET_GLOBAL_INT"]:
        # ArduPlane: the navigation target, while flying in a navigating mode
        nav, frame = getattr(v, "nav", None), getattr(v, "frame", None)
        if nav is None or frame is None or not (s.armed and not s.on_ground) or control_bits(int(s.mode)) != _CONTROLS:
            return None
        lat, lon = frame.to_geodetic(nav.next_wp.x, nav.next_wp.y)
        mask = 0b0000110111111000     # position only
        return M.MAVLink_position_target_global_int_message(tb, M.MAV_FRAME_GLOBAL, mask, _i(lat * 1e7, *i32),
                                                            _i(lon * 1e7, *i32), float(nav.next_wp.alt),
                                                            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return None


def _wind(v: Any) -> tuple[float, float]:
    ac = getattr(v, "ac", None)
    if ac is not None and hasattr(ac, "wind"):
        we, wn = ac.wind
        return float(we), float(wn)
    return tuple(getattr(v, "wind_ms", (0.0, 0.0)))  # type: ignore[return-value]
