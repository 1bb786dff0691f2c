"""The ground-station flow: route a flying aircraft to a loiter over a sensor, verified and checked.

:func:`fly_to_sensor` on a connected :class:`~loiterpath.link.Link`:

1. asks for telemetry (GLOBAL_POSITION_INT, VFR_HUD at 10 Hz, MISSION_CURRENT at 2 Hz), timing each
   COMMAND_LONG/COMMAND_ACK exchange (median: the command round trip ``rtt_cmd``), then times three
   MISSION_REQUEST_LIST -> MISSION_COUNT exchanges (median: the mission round trip ``rtt_mis``);
2. reads the flight parameters (roll limit, cruise airspeed, L1 period/damping); the home altitude
   comes from GLOBAL_POSITION_INT (AMSL minus relative);
3. watches the aircraft for ``state_window_s``: position, ground velocity, course rate (turn rate,
   least-squares fit), the true airspeed (|ground velocity - the given wind|: the plan's times use
   it, :func:`measured_true_airspeed`) and the vehicle clock's rate against the wall clock (a
   simulator may run faster than real time);
4. plans a draft (with a waypoint at the path's start when the vehicle is already in AUTO, where
   ArduPlane would track the first leg from the running mission's target) and times the link
   with it (``calibration``, below), then **predicts the pose at the moment the new mission
   becomes active** and plans from it (below);
5. uploads, verifies by download, makes item 1 (ArduPilot; 0 on PX4) current and switches to AUTO;
6. follows MISSION_CURRENT and the position until the loiter is captured (on the flown circle
   within max(8 %, 5 m), course within 20 deg of the tangent in the planned direction, held for 5 s
   of vehicle time) or a timeout; with ``until="turns"`` (the default) it then follows
   MISSION_ITEM_REACHED / MISSION_CURRENT until the target ``NAV_LOITER_TURNS`` is completed (the
   vehicle moves on to the next item) and the aircraft has swept the planned turns about the sensor
   since the capture (30 deg margin; what the checker counts), bounded only by a safety limit of
   1.3 x the plan's wind-aware lap time (``Plan.extra["loiter_turn_time_s"]``) per turn + 15 s;
   all the while recording a .tlog;
7. hands the track to :func:`loiterpath.check.check_track` when that package is present.

Latency model (wall seconds, every term measured on this link). An upload of ``n`` items is
``n + 1`` request/item exchanges plus the ACK, its verifying download (which precedes the switch)
``n + 2``, and the vehicle acts on the switch after the set-current round trip and half the mode
command's (half the set-current round trip when it is already in AUTO), so counted from the
newest telemetry sample the new mission becomes active after::

    T = t_since_sample + t_plan + (2 n + 3) * e_mis + 1.5 * rtt_cmd     (0.5 * rtt_cmd in AUTO)

``t_plan`` is the measured time of a planning pass (a warm one), ``n`` the item count of a draft
plan, ``rtt_cmd`` the median COMMAND_LONG round trip (at most ``e_mis`` after a calibration upload:
the step-1 commands are the session's first, cold exchanges). ``e_mis`` is the *effective* wall time per
mission exchange, and a bare round trip underestimates it: each exchange also costs the GCS its
processing of the MISSION_REQUEST (matching, encoding, the telemetry, .tlog and listener work for
everything received in between), the vehicle its storing of the item, and both sides their
scheduling (on the embedded simulator the physics thread shares the interpreter and now and then
holds it for a few ms; a loaded machine adds more). The MISSION_REQUEST_LIST probes of step 1 (their
median is a bare round trip) were 3-4 x too short against real uploads there, so the prediction was
consistently low. ``calibration`` therefore times the real operation before the real upload:

* ``"upload"``: upload + verify the draft plan itself, ``e_mis = t / (2 n_draft + 3)`` (it also warms
  both ends' code paths, so the real upload is steadier); the real plan replaces it a moment later;
* ``"download"``: a timed download of the vehicle's current mission, ``e_mis = max(probe,
  t / (items + 1))``: no side effect, but item storing on the vehicle is not in it;
* ``"probe"``: the probes alone (the old model);
* ``"auto"`` (default): ``"upload"`` unless the vehicle is in AUTO (where a stored mission is what it
  flies), then ``"download"``.

What stays out of the model is jitter: a single upload's scheduling stalls (a few ms each on a
loaded machine) are random and not predictable from the calibration; the lead below absorbs them.
The caller may pass ``latency_s`` instead (e.g. the previous run's measured
``FlyResult.actual_latency_s``); then nothing is calibrated. The vehicle-time horizon is
``T * clock_rate`` plus
``lead_m / groundspeed`` (default 15 m): the plan deliberately starts that far ahead so that
latency jitter leaves the aircraft just before the path's start, never past it (a path whose first
arc begins behind the aircraft can be flown as a full extra circle). The pose is dead-reckoned
over the horizon along a constant-curvature arc: measured ground speed and course rate held
constant (a straight line below 0.5 deg/s). Wind enters only through the measured ground
velocity. If the real upload runs so late that the aircraft is more than ``replan_m`` (default
0.8 x ``lead_m``) further along than predicted (packet loss, a slow radio), the flow plans and
uploads again from a new prediction (at most ``max_replans`` times) rather than start a path the
aircraft has already passed. The moment the vehicle acted on the switch is taken as the middle of
the mode command's round trip; ``FlyResult`` reports it and the model's error at that moment.

Caveat: on ArduPilot, ``MISSION_COUNT`` truncates the stored mission at once; a vehicle flying
the old mission in AUTO keeps its current target during the (sub-second) upload, but a failed
upload leaves a partial mission (reported as such). With ``calibration="upload"`` the vehicle
holds the (verified) draft between the two uploads; a failure then leaves the draft or a partial
mission, never switched to.
"""

from __future__ import annotations

import logging
import math
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

from .errors import InputError, OperationError
from .geo import WGS84
from .progress import ProgressCallback

log = logging.getLogger(__name__)

CAPTURE_RADIUS_FRACTION = 0.08
CAPTURE_RADIUS_MIN_M = 5.0
CAPTURE_HEADING_DEG = 20.0
CAPTURE_HOLD_S = 5.0
LOITER_COMMANDS = (17, 18, 19)
#: with ``until="turns"``, angle (deg) swept about the sensor beyond the planned turns before stopping
SWEEP_MARGIN_DEG = 30.0


@dataclass(frozen=True)
class AircraftState:
    """What the aircraft was doing over the observation window (vehicle clock, seconds)."""

    time_s: float
    received_s: float
    lat_deg: float
    lon_deg: float
    alt_rel_m: float
    alt_amsl_m: float
    course_deg: float
    groundspeed_ms: float
    turn_rate_dps: float  # course rate, positive = turning right (clockwise seen from above)
    clock_rate: float  # vehicle seconds per wall second
    airspeed_ms: float
    mode: str


@dataclass(frozen=True)
class PredictedPose:
    """Dead-reckoned pose ``horizon_s`` vehicle seconds after the state (constant speed and turn rate)."""

    lat_deg: float
    lon_deg: float
    alt_rel_m: float
    heading_deg: float
    horizon_s: float


@dataclass(frozen=True)
class LatencyEstimate:
    """Predicted time (wall s) until the new mission is active, and how it was obtained."""

    rtt_s: float
    items: int
    plan_s: float
    transfer_s: float
    switch_s: float
    total_s: float
    source: str  # "measured" or "given"
    #: how ``rtt_s`` (wall s per mission exchange) was measured: "upload" (a timed calibration upload
    #: of the draft), "download" (a timed read of the vehicle's mission), "probe" (MISSION_REQUEST_LIST
    #: round trips only), "given"
    calibration: str = "probe"


@dataclass(frozen=True)
class FlyResult:
    """The outcome of :func:`fly_to_sensor`. Times: wall seconds unless named ``*_vehicle_s``.

    ``captured`` is True only when the loiter was seen captured; ``report`` is the checker's report
    (None when the checker is not installed or ``check=False``); ``actual_latency_s`` is the measured
    time from the state sample to the moment the vehicle acted on the switch (feed it to the next
    run's ``latency_s``); ``prediction_error_m`` the distance between the latency model's pose (without
    the lead) and the aircraft's position at that moment; ``predicted`` is the plan's start (with the
    lead).
    """

    plan: Any
    upload: Any
    state: AircraftState
    predicted: PredictedPose
    latency: LatencyEstimate
    actual_latency_s: float
    prediction_error_m: Optional[float]
    mission_start_vehicle_s: float
    captured: bool
    capture_vehicle_s: Optional[float]
    flight_wall_s: float
    track_path: Optional[Path]
    report: Any
    replans: int
    notes: tuple[str, ...] = ()


# ----------------------------------------------------------------------------- pure helpers
def predict_pose(lat_deg: float, lon_deg: float, alt_rel_m: float, course_deg: float,
                 groundspeed_ms: float, turn_rate_dps: float, horizon_s: float) -> PredictedPose:
    """Dead-reckon along a constant-curvature arc (or a straight line below 0.5 deg/s) on WGS84."""
    if horizon_s < 0 or not math.isfinite(horizon_s):
        raise InputError(f"prediction horizon must be >= 0 s, got {horizon_s!r}")
    v = max(groundspeed_ms, 0.0)
    if abs(turn_rate_dps) < 0.5 or v < 0.5:
        dist = v * horizon_s
        lon2, lat2, _ = WGS84.fwd(lon_deg, lat_deg, course_deg, dist) if dist > 0 else (lon_deg, lat_deg, 0)
        return PredictedPose(float(lat2), float(lon2), alt_rel_m, course_deg % 360.0, horizon_s)
    w = math.radians(turn_rate_dps)
    r = v / abs(w)
    dpsi = w * horizon_s  # course change (rad), positive = right
    c0 = math.radians(course_deg)
    # displacement in the local north/east frame of a right (+) or left (-) arc
    north = (math.sin(c0 + dpsi) - math.sin(c0)) * v / w
    east = (-math.cos(c0 + dpsi) + math.cos(c0)) * v / w
    dist = math.hypot(north, east)
    az = math.degrees(math.atan2(east, north))
    lon2, lat2, _ = WGS84.fwd(lon_deg, lat_deg, az, dist) if dist > 1e-6 else (lon_deg, lat_deg, 0)
    del r
    return PredictedPose(float(lat2), float(lon2), alt_rel_m, (course_deg + math.degrees(dpsi)) % 360.0,
                         horizon_s)


def estimate_latency(rtt_mission_s: float, rtt_command_s: float, items: int, plan_s: float,
                     since_sample_s: float, *, already_auto: bool = False,
                     calibration: str = "probe") -> LatencyEstimate:
    """The module's model (wall seconds)::

        since + plan + (2 n + 3) rtt_mission + (1.5 | 0.5) rtt_command

    ``rtt_mission`` is the measured wall time per mission exchange (GCS processing included);
    the switch is the set-current round trip plus half the mode command's (the vehicle acts about
    half way through it), or half the set-current round trip when the vehicle is already in AUTO.
    """
    transfer = (2 * items + 3) * rtt_mission_s
    switch = (0.5 if already_auto else 1.5) * rtt_command_s
    return LatencyEstimate(rtt_s=rtt_mission_s, items=items, plan_s=plan_s, transfer_s=transfer,
                           switch_s=switch, total_s=since_sample_s + plan_s + transfer + switch,
                           source="measured", calibration=calibration)


def _wrap180(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def measured_true_airspeed(samples: Sequence[Any], wind_ms: Sequence[float] = (0.0, 0.0)) -> Optional[float]:
    """Mean true airspeed (m/s) over telemetry samples: |ground velocity - wind| with the vertical
    speed, from ``vn_ms``/``ve_ms``/``vd_ms`` (else ground speed and course); ``wind_ms`` (east,
    north) m/s. None without samples or when it is not a flying speed (< 5 m/s)."""
    we, wn = float(wind_ms[0]), float(wind_ms[1])
    speeds = []
    for s in samples:
        vn, ve = getattr(s, "vn_ms", None), getattr(s, "ve_ms", None)
        if vn is None or ve is None:
            c = math.radians(s.course_deg)
            vn, ve = s.groundspeed_ms * math.cos(c), s.groundspeed_ms * math.sin(c)
        vd = getattr(s, "vd_ms", 0.0) or 0.0
        v = math.sqrt((ve - we) ** 2 + (vn - wn) ** 2 + vd * vd)
        if math.isfinite(v):
            speeds.append(v)
    if not speeds:
        return None
    tas = statistics.fmean(speeds)
    return tas if tas >= 5.0 else None


def measure_state(samples: Sequence[Any]) -> AircraftState:
    """AircraftState from consecutive TelemetrySamples (the last one is the state; rates by fit)."""
    if not samples:
        raise OperationError("no position telemetry from the vehicle (GLOBAL_POSITION_INT)")
    last = samples[-1]
    first = samples[0]
    dt_v = last.time_s - first.time_s
    dt_w = last.received_s - first.received_s
    clock_rate = dt_v / dt_w if dt_w > 0.2 and dt_v > 0 else 1.0
    courses = [s.course_deg for s in samples]
    turn = 0.0
    if dt_v > 0.2 and len(samples) >= 3:
        unwrapped = [courses[0]]
        for c in courses[1:]:
            unwrapped.append(unwrapped[-1] + _wrap180(c - unwrapped[-1]))
        ts = [s.time_s - first.time_s for s in samples]
        tm, cm = statistics.fmean(ts), statistics.fmean(unwrapped)
        den = sum((t - tm) ** 2 for t in ts)
        if den > 0:
            turn = sum((t - tm) * (c - cm) for t, c in zip(ts, unwrapped)) / den
    speed = statistics.fmean(s.groundspeed_ms for s in samples[-3:])
    return AircraftState(time_s=last.time_s, received_s=last.received_s, lat_deg=last.lat_deg,
                         lon_deg=last.lon_deg, alt_rel_m=last.alt_rel_m, alt_amsl_m=last.alt_amsl_m,
                         course_deg=last.course_deg, groundspeed_ms=speed, turn_rate_dps=turn,
                         clock_rate=clock_rate, airspeed_ms=last.airspeed_ms, mode=last.mode)


def loiter_item_index(mission, sensor_lat: float, sensor_lon: float) -> int:
    """Index of the first loiter item centred on the sensor (within 2 m)."""
    for i, it in enumerate(mission.items):
        if it.command in LOITER_COMMANDS and i > (0 if mission.has_home else -1):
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


def _hold_follows(mission, loiter_seq: int) -> bool:
    """True when the next navigation item after the target loiter is a loiter at the same centre."""
    items = mission.items
    for it in items[loiter_seq + 1:]:
        if it.command in LOITER_COMMANDS:
            _, _, d = WGS84.inv(items[loiter_seq].lon_deg, items[loiter_seq].lat_deg, it.lon_deg, it.lat_deg)
            return d <= 2.0
        if it.command < 100:  # another navigation command (waypoint, RTL, land, ...); DO/CONDITION are >= 112
            return False
    return False


# ----------------------------------------------------------------------------- the flow
def _timed(fn, *args, **kwargs) -> tuple[Any, float]:
    t0 = time.monotonic()
    out = fn(*args, **kwargs)
    return out, time.monotonic() - t0


def mission_round_trip(link, *, timeout_s: float = 1.0) -> Optional[float]:
    """Seconds for one mission-protocol exchange (MISSION_REQUEST_LIST -> MISSION_COUNT), or None.

    The probe ends with MISSION_ACK(ACCEPTED) so a PX4 vehicle leaves its download state at once.
    """
    from .link.mission import _is_mission_msg
    from .mission.items import MAV_MISSION_ACCEPTED, MAV_MISSION_TYPE_MISSION

    t0 = time.monotonic()
    link.send(link.mav.mission_request_list_encode(link.target_system, link.target_component,
                                                   MAV_MISSION_TYPE_MISSION))
    msg = link.recv_match("MISSION_COUNT", timeout_s, condition=lambda m: _is_mission_msg(link, m))
    dt = time.monotonic() - t0
    link.send(link.mav.mission_ack_encode(link.target_system, link.target_component, MAV_MISSION_ACCEPTED,
                                          MAV_MISSION_TYPE_MISSION))
    return dt if msg is not None else None


def fly_to_sensor(link, *, sensor_lat: float, sensor_lon: float, radius_m: float, loiter_alt_m: float,
                  direction: str = "either", turns: float = 1, turn_radius_m: Optional[float] = None,
                  after: str = "loiter", wind_ms: Sequence[float] = (0.0, 0.0), encoding: Optional[str] = None,
                  progress: Optional[ProgressCallback] = None, record_tlog: Optional[str | Path] = None,
                  check: bool = True, until: str = "turns", capture_timeout_s: Optional[float] = None,
                  latency_s: Optional[float] = None, max_replans: int = 1, replan_m: Optional[float] = None,
                  state_window_s: float = 1.0, telemetry_hz: float = 10.0, lead_m: float = 15.0,
                  upload_timeout_s: float = 1.5, retries: int = 5, plan_options: Optional[dict] = None,
                  calibration: str = "auto") -> FlyResult:
    """Plan from the predicted pose, upload + verify, start, follow until captured; see the module doc.

    ``until``: ``"capture"`` stops following once the loiter is captured; ``"turns"`` (default)
    keeps recording for the planned turns (so the checker can count them). ``capture_timeout_s``:
    vehicle seconds to wait for the capture after the switch (default
    ``max(60, 3 * plan.expected_time_s)``). ``latency_s``: use this (wall s, e.g. the previous run's
    ``actual_latency_s``) instead of the measured model. ``calibration``: how the mission exchange
    time is measured (module doc): ``"auto"`` (a calibration upload of the draft unless the vehicle
    is in AUTO, then a timed download), ``"upload"``, ``"download"`` or ``"probe"``.
    ``record_tlog``: path of the .tlog to write.
    Raises :class:`~loiterpath.link.LinkError` (upload/verify/switch failures, with
    ``mission_may_be_partial``), :class:`InputError` for bad arguments.
    """
    from .link import mission as lmission
    from .link.telemetry import TelemetryState, TlogRecorder
    from .link.vehicle import mode_number, read_flight_params, request_message_interval, set_mode

    if until not in ("capture", "turns"):
        raise InputError(f"until must be 'capture' or 'turns', got {until!r}")
    if calibration not in ("auto", "upload", "download", "probe"):
        raise InputError(f"calibration must be 'auto', 'upload', 'download' or 'probe', got {calibration!r}")
    from .mission import make_plan

    notes: list[str] = []
    recorder = TlogRecorder(link, record_tlog) if record_tlog is not None else None
    positions: list = []
    tracker = TelemetryState(link.autopilot, link.target_system)
    if link.last_heartbeat is not None:
        tracker.update(link.last_heartbeat)
    fresh: list = []
    reached: list = []  # MISSION_ITEM_REACHED seqs

    def keep(msg) -> None:
        if msg.get_srcSystem() != link.target_system:
            return
        if msg.get_type() == "MISSION_ITEM_REACHED":
            reached.append(int(msg.seq))
        s = tracker.update(msg)
        if s is not None:
            positions.append(msg)
            fresh.append(s)

    def take_fresh() -> list:
        out = list(fresh)
        fresh.clear()
        return out

    def next_sample(after_s: float, timeout_s: float = 2.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for s in take_fresh():
                if s.received_s > after_s:
                    return s
            link.recv(0.05)
        return None

    link.add_listener(keep)
    report_progress = progress or (lambda d, t, w: None)
    try:
        report_progress(0, 5, "reading the aircraft's state")
        cmd_rtts = []
        for name, hz in (("GLOBAL_POSITION_INT", telemetry_hz), ("VFR_HUD", telemetry_hz),
                         ("MISSION_CURRENT", min(telemetry_hz, 2.0))):
            try:
                _, dt = _timed(request_message_interval, link, name, hz)
                cmd_rtts.append(dt)
            except OperationError as exc:
                notes.append(f"could not set the {name} rate: {exc}")
        mission_rtts = [dt for dt in (mission_round_trip(link) for _ in range(3)) if dt is not None]
        if not mission_rtts:
            notes.append("no answer to MISSION_REQUEST_LIST: upload latency modelled from command round trips")
        params = read_flight_params(link)
        if params.l1_period_s is None:
            notes.append("L1 period parameter not read: planning with 15 s")
        obs = []
        t_end = time.monotonic() + state_window_s
        while time.monotonic() < t_end or len(obs) < 3:
            s = next_sample(obs[-1].received_s if obs else 0.0, timeout_s=5.0)
            if s is None:
                raise OperationError("no position telemetry from the vehicle (GLOBAL_POSITION_INT) for 5 s")
            obs.append(s)
            obs.extend(take_fresh())
        state = measure_state(obs)
        rtt_cmd = statistics.median(cmd_rtts) if cmd_rtts else None
        rtt_mis = statistics.median(mission_rtts) if mission_rtts else None
        if rtt_mis is None and rtt_cmd is None:
            raise OperationError("the vehicle answered neither commands nor mission requests: cannot "
                                 "measure the link latency (is it the right vehicle, does it need signing?)")
        rtt_mis = rtt_mis if rtt_mis is not None else rtt_cmd
        rtt_cmd = rtt_cmd if rtt_cmd is not None else rtt_mis
        home_alt = state.alt_amsl_m - state.alt_rel_m
        plan_kw = dict(plan_options or {})
        plan_kw.update(sensor_lat=sensor_lat, sensor_lon=sensor_lon, radius_m=radius_m,
                       loiter_alt_m=loiter_alt_m, direction=direction, turns=turns, after=after,
                       wind_ms=tuple(wind_ms), autopilot="ardupilot" if link.autopilot == "ardupilot" else "px4",
                       encoding=encoding, home=(state.lat_deg, state.lon_deg, home_alt))
        airspeed = params.airspeed_cruise_ms
        if airspeed is None and math.isfinite(state.airspeed_ms) and state.airspeed_ms > 1:
            airspeed = state.airspeed_ms
            notes.append("cruise airspeed parameter not read: using the VFR_HUD airspeed")
        if turn_radius_m is not None:
            plan_kw["turn_radius_m"] = turn_radius_m
            if airspeed:
                plan_kw["airspeed_ms"] = airspeed
        else:
            if params.roll_limit_deg is None or airspeed is None:
                raise OperationError("cannot read the roll limit (ROLL_LIMIT_DEG / LIM_ROLL_CD) or cruise "
                                     "airspeed (AIRSPEED_CRUISE / TRIM_ARSPD_CM): give the turn radius")
            plan_kw.update(airspeed_ms=airspeed, bank_limit_deg=params.roll_limit_deg)
        if "true_airspeed_ms" not in plan_kw:
            tas = measured_true_airspeed(obs, plan_kw["wind_ms"])
            if tas is not None:
                plan_kw["true_airspeed_ms"] = tas
                notes.append(f"times planned at the measured true airspeed {tas:.1f} m/s "
                             "(ground velocity minus the given wind)")
        if params.l1_period_s is not None:
            plan_kw.setdefault("l1_period_s", params.l1_period_s)
        if params.l1_damping is not None:
            plan_kw.setdefault("l1_damping", params.l1_damping)

        if not (math.isfinite(lead_m) and lead_m >= 0):
            raise InputError(f"lead_m must be >= 0 m, got {lead_m!r}")

        def plan_from(st: AircraftState, horizon_wall_s: float):
            lead_s = lead_m / st.groundspeed_ms if st.groundspeed_ms > 1.0 else 0.0
            pose = predict_pose(st.lat_deg, st.lon_deg, st.alt_rel_m, st.course_deg, st.groundspeed_ms,
                                st.turn_rate_dps, horizon_wall_s * st.clock_rate + lead_s)
            plan = make_plan(start_lat=pose.lat_deg, start_lon=pose.lon_deg, start_alt_m=pose.alt_rel_m,
                             heading_deg=pose.heading_deg, **plan_kw)
            return pose, plan

        try:
            in_auto = link.custom_mode is not None and link.custom_mode == mode_number(link, "AUTO")[0]
        except (InputError, OperationError):
            in_auto = False
        if in_auto:
            # ArduPlane would track a first waypoint leg from the running mission's target
            plan_kw.setdefault("start_waypoint", True)
        report_progress(1, 5, "planning from the predicted pose")
        (_, draft), _ = _timed(plan_from, state, 0.0)  # warms the planner's caches
        # a second pass from another pose (no cache hit) measures planning time and the item count
        (_, draft), t_plan = _timed(plan_from, state, 0.5 / max(state.clock_rate, 1e-3))
        how = "probe" if latency_s is not None else calibration
        if how == "auto":
            how = "download" if in_auto else "upload"
        if how == "upload":
            # time the very operation the switch waits for: upload + verify of the draft (the vehicle
            # is not in AUTO, so it does not fly the stored mission; the real plan replaces it)
            report_progress(1, 5, "timing the link (calibration upload of a draft plan)")
            t0 = time.monotonic()
            lmission.upload(link, draft.mission, timeout_s=upload_timeout_s, retries=retries)
            rtt_mis = (time.monotonic() - t0) / (2 * len(draft.mission.items) + 3)
            # a command is one request/reply through the same two loops; the step-1 command probes
            # are the first, cold exchanges of the session (tens of ms under load): the warm,
            # effective mission exchange time bounds them
            rtt_cmd = min(rtt_cmd, rtt_mis)
        elif how == "download":
            t0 = time.monotonic()
            try:
                current = lmission.download(link, timeout_s=upload_timeout_s, retries=retries)
            except OperationError as exc:
                notes.append(f"calibration download failed ({exc}): upload latency modelled from probes")
                how = "probe"
            else:
                rtt_mis = max(rtt_mis, (time.monotonic() - t0) / (len(current.items) + 1))
        replans = 0
        while True:
            for _ in range(100000):  # read what is queued so the state is the newest one
                if link.recv(0.0) is None:
                    break
            obs.extend(take_fresh())
            window = [o for o in obs if o.received_s >= obs[-1].received_s - state_window_s]
            state = measure_state(window if len(window) >= 3 else obs[-3:])
            since = time.monotonic() - state.received_s
            n = len(draft.mission.items)
            if latency_s is not None:
                latency = LatencyEstimate(rtt_mis, n, t_plan, float(latency_s), 0.0,
                                          float(latency_s) + since, "given", "given")
            else:
                latency = estimate_latency(rtt_mis, rtt_cmd, n, t_plan, since,
                                           already_auto=in_auto, calibration=how)
            (predicted, plan), t_plan = _timed(plan_from, state, latency.total_s)
            t_upload0 = time.monotonic()
            report_progress(2, 5, "uploading and verifying")
            up = lmission.upload(link, plan.mission, timeout_s=upload_timeout_s, retries=retries,
                                 progress=progress)
            elapsed = time.monotonic() - state.received_s + latency.switch_s
            late_m = (elapsed - latency.total_s) * state.clock_rate * state.groundspeed_ms
            limit = replan_m if replan_m is not None else max(0.8 * lead_m, 5.0)
            if late_m > limit and replans < max_replans:
                replans += 1
                notes.append(f"upload took {time.monotonic() - t_upload0:.2f} s, the aircraft {late_m:.0f} m "
                             "further than predicted: planned and uploaded again")
                draft = plan
                if latency_s is not None:
                    latency_s = elapsed
                else:
                    rtt_mis = max(rtt_mis, (time.monotonic() - t_upload0) / (2 * n + 3))
                continue
            break
        report_progress(3, 5, "switching to the new mission")
        reached.clear()  # from here on, items of the new mission
        t_cur = time.monotonic()
        lmission.set_current(link, 1 if plan.mission.has_home else 0)
        change = set_mode(link, "AUTO")
        # The vehicle acts on a command about half way through its round trip; already in AUTO,
        # setting the current item is what starts the new mission.
        t_switch = (t_cur + change.sent_s) / 2 if change.already else (change.sent_s + change.acked_s) / 2
        actual_latency = t_switch - state.received_s
        start_vehicle = state.time_s + actual_latency * state.clock_rate
        after_switch = next_sample(change.confirmed_s)
        pred_err = None
        if after_switch is not None:
            # where the model put the aircraft at activation (without the lead) against where it was,
            # back-propagated from the first sample after the switch
            model = predict_pose(state.lat_deg, state.lon_deg, state.alt_rel_m, state.course_deg,
                                 state.groundspeed_ms, state.turn_rate_dps, latency.total_s * state.clock_rate)
            back = max(after_switch.time_s - start_vehicle, 0.0)
            lon_b, lat_b, _ = WGS84.fwd(after_switch.lon_deg, after_switch.lat_deg,
                                        (after_switch.course_deg + 180.0) % 360.0,
                                        back * after_switch.groundspeed_ms)
            _, _, d = WGS84.inv(model.lon_deg, model.lat_deg, lon_b, lat_b)
            pred_err = float(d)

        report_progress(4, 5, "flying to the sensor")
        loiter_seq = loiter_item_index(plan.mission, sensor_lat, sensor_lon)
        timeout_v = capture_timeout_s if capture_timeout_s is not None else max(60.0, 3.0 * plan.expected_time_s)
        # until="turns": follow until the vehicle has completed the target LOITER_TURNS (MISSION_ITEM_REACHED
        # of it, or MISSION_CURRENT past it) and the aircraft has swept the planned turns about the sensor
        # since the capture (what the checker counts; 1 turn when turns is 0); the wind-aware lap time
        # only bounds the wait
        lap_v = loiter_lap_time_s(plan)
        sweep_turns = float(turns) if float(turns) > 0 else 1.0
        sweep_goal = sweep_turns * 360.0 + SWEEP_MARGIN_DEG
        turns_v = (sweep_turns * lap_v * 1.3 + CAPTURE_HOLD_S + 10.0) if until == "turns" else 0.0
        hold_after = _hold_follows(plan.mission, loiter_seq)
        captured = False
        capture_t = None
        held_since = None
        sweep = 0.0
        last_az = None
        item_done = False
        cw = plan.direction == "cw"
        t_follow = time.monotonic()
        wall_limit = (timeout_v + turns_v) / max(state.clock_rate, 1e-3) + 10.0
        last_seen = time.monotonic()
        while time.monotonic() - t_follow < wall_limit:
            link.recv(0.1)
            batch = take_fresh()
            if batch:
                last_seen = time.monotonic()
            elif time.monotonic() - last_seen > 10.0:
                from .link.errors import LinkLost
                raise LinkLost("lost link: no position from the vehicle for 10 s while it flies the new mission "
                               "(the mission itself was uploaded and verified)")
            done = False
            if not item_done and any(r >= loiter_seq for r in reached):
                item_done = True
            for s in batch:
                if s.mission_seq is not None and s.mission_seq > loiter_seq:
                    item_done = True
                if held_since is not None:
                    az = WGS84.inv(sensor_lon, sensor_lat, s.lon_deg, s.lat_deg)[0]
                    if last_az is not None:
                        sweep += _wrap180(az - last_az) * (1.0 if cw else -1.0)
                    last_az = az
                if captured:
                    if ((item_done and (sweep >= sweep_goal or not hold_after))
                            or s.time_s - (start_vehicle + capture_t) >= turns_v):
                        done = True
                    continue
                if s.time_s - start_vehicle > timeout_v:
                    done = True
                    break
                seq = s.mission_seq if s.mission_seq is not None else -1
                if progress is not None:
                    progress(min(max(seq, 0), loiter_seq), loiter_seq, f"flying item {max(seq, 0)}")
                if seq >= loiter_seq and on_circle(s, sensor_lat, sensor_lon, plan.circle_radius_m,
                                                   plan.direction):
                    if held_since is None:
                        held_since = s.time_s
                        sweep = 0.0
                        last_az = WGS84.inv(sensor_lon, sensor_lat, s.lon_deg, s.lat_deg)[0]
                    if s.time_s - held_since >= CAPTURE_HOLD_S:
                        captured = True
                        capture_t = held_since - start_vehicle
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
        flight_wall = time.monotonic() - t_follow
    finally:
        link.remove_listener(keep)
        track_path = recorder.close() if recorder is not None else None

    report = None
    if check:
        try:
            from .check import Track, check_track
        except ImportError:
            notes.append("checker not installed: track not checked")
        else:
            try:
                track = Track.from_messages(positions, source=str(track_path) if track_path else "live")
                report = check_track(plan, track, start_time_s=start_vehicle)
            except InputError as exc:
                notes.append(f"track not checked: {exc}")
    report_progress(5, 5, "done")
    return FlyResult(plan=plan, upload=up, state=state, predicted=predicted, latency=latency,
                     actual_latency_s=actual_latency, prediction_error_m=pred_err,
                     mission_start_vehicle_s=start_vehicle, captured=captured, capture_vehicle_s=capture_t,
                     flight_wall_s=flight_wall, track_path=track_path, report=report, replans=replans,
                     notes=tuple(notes) + tuple(up.notes))


__all__ = ["AircraftState", "FlyResult", "LatencyEstimate", "PredictedPose", "estimate_latency",
           "fly_to_sensor", "loiter_item_index", "measure_state", "measured_true_airspeed", "mission_round_trip", "on_circle",
           "predict_pose"]
