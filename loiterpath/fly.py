"""The ground-station flow: route a flying aircraft to a loiter over a sensor, verified and checked.

:func:`fly_to_sensor` on a connected :class:`~loiterpath.link.Link` runs the steps of
:mod:`loiterpath.flow`, each a small module:

1. **observe** (:mod:`~loiterpath.flow.observe`): discard telemetry queued before the call, ask for
   GLOBAL_POSITION_INT, VFR_HUD and MISSION_CURRENT at ``telemetry_hz`` and for the autopilot's wind
   (ArduPilot WIND, PX4 WIND_COV), read the flight parameters, then fit the vehicle clock (refusing
   an implausible or unsteady one) and the state (position, course, turn rate, true airspeed);
2. **model the link** (:mod:`~loiterpath.flow.linkmodel`): time the command and mission exchanges
   (a download of the vehicle's mission, which the hand-over needs anyway);
3. **choose the moment** (:mod:`~loiterpath.flow.moment`): far enough ahead to cover the worst-case
   upload + verify with margin, and predict the pose there on what the aircraft flies until then
   (its hold circle, wind included, or its current leg);
4. **plan** from that pose (:func:`loiterpath.mission.make_plan`; the wind is the user's, else the
   vehicle's estimate) and refuse an implausible plan (:mod:`~loiterpath.flow.sanity`);
5. **hand over** (:mod:`~loiterpath.flow.handover`): upload and verify while the aircraft flies on
   undisturbed (in AUTO the running hold is kept at its index), wait for the moment, switch
   ``uplink`` before it; if the upload finished too late, choose a later moment and plan again
   (at most ``max_replans`` times); measure where the aircraft really started against the plan's
   start (:attr:`FlyResult.start_error`);
6. **follow** (:mod:`~loiterpath.flow.follow`) until the loiter is captured and its turns flown,
   recording a .tlog;
7. **check** the track with :func:`loiterpath.check.check_track`.

The timing model and its measured figures: ``docs/handover.md``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

from .errors import InputError, OperationError
from .geo import WGS84
from .flow.follow import (CAPTURE_HEADING_DEG, CAPTURE_HOLD_S, CAPTURE_RADIUS_FRACTION,  # noqa: F401
                          CAPTURE_RADIUS_MIN_M, LOITER_COMMANDS, SWEEP_MARGIN_DEG, follow,
                          hold_follows, loiter_item_index, loiter_lap_time_s, on_circle)
from .flow.handover import (StartError, Switch, activation_from_telemetry, keep_running_hold, send_time,
                            start_error, switch_now, wait_for_moment)
from .flow.linkmodel import LatencyEstimate, LinkModel, estimate_latency, measure_link, mission_round_trip
from .flow.moment import HandoverMoment, PredictedPose, choose_moment, fit_hold, predict_pose
from .flow.observe import (AircraftState, Observer, check_fresh, drain, fit_clock, measure_state,
                           measured_true_airspeed)
from .flow.sanity import check_plan
from .flow.wind import WindEstimate, choose_wind
from .progress import ProgressCallback

log = logging.getLogger(__name__)

_hold_follows = hold_follows  # the name the tests and older callers use

#: how long (wall s) the switch may come after the moment it was planned for before re-planning
LATE_TOLERANCE_S = 0.0


@dataclass(frozen=True)
class FlyResult:
    """The outcome of :func:`fly_to_sensor`. Times: wall seconds unless named ``*_vehicle_s``.

    ``captured`` is True only when the loiter was seen captured; ``report`` is the checker's report
    (None when the checker is not installed or ``check=False``); ``actual_latency_s`` is the time
    from the state sample to the moment the vehicle acted on the switch; ``prediction_error_m`` the
    distance between the plan's start and the aircraft's position at that moment (``start_error``
    splits it along and across the start heading); ``predicted`` is the plan's start.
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
    start_error: Optional[StartError] = None
    moment: Optional[HandoverMoment] = None
    switch: Optional[Switch] = None
    wind: Optional[WindEstimate] = None
    call_wall_s: float = 0.0  # monotonic clock at the call: capture_vehicle_s counts from the switch


def _set_rates(link, telemetry_hz: float, notes: list) -> list[float]:
    from .link.vehicle import request_message_interval

    rtts = []
    wind_msg = "WIND_COV" if link.autopilot == "px4" else "WIND"
    for name, hz in (("GLOBAL_POSITION_INT", telemetry_hz), ("VFR_HUD", telemetry_hz),
                     ("MISSION_CURRENT", telemetry_hz), (wind_msg, 2.0)):
        t0 = time.monotonic()
        try:
            request_message_interval(link, name, hz)
        except OperationError as exc:
            if name != wind_msg:
                notes.append(f"could not set the {name} rate: {exc}")
            continue
        rtts.append(time.monotonic() - t0)
    return rtts


def _plan_options(link, state: AircraftState, samples: Sequence[Any], wind: WindEstimate, *, sensor_lat,
                  sensor_lon, radius_m, loiter_alt_m, direction, turns, after, encoding, turn_radius_m,
                  plan_options, notes: list) -> dict:
    """make_plan's keyword arguments from the observation (everything but the start pose)."""
    from .link.vehicle import read_flight_params

    params = read_flight_params(link)
    if params.l1_period_s is None:
        notes.append("L1 period parameter not read: planning with 15 s")
    kw = dict(plan_options or {})
    home_alt = state.alt_amsl_m - state.alt_rel_m
    kw.update(sensor_lat=sensor_lat, sensor_lon=sensor_lon, radius_m=radius_m, loiter_alt_m=loiter_alt_m,
              direction=direction, turns=turns, after=after, wind_ms=wind.vector,
              autopilot="ardupilot" if link.autopilot == "ardupilot" else "px4", encoding=encoding,
              home=(state.lat_deg, state.lon_deg, home_alt))
    airspeed = params.airspeed_cruise_ms
    if airspeed is None and math.isfinite(state.airspeed_ms) and state.airspeed_ms > 1:
        airspeed = state.airspeed_ms
        notes.append("cruise airspeed parameter not read: using the VFR_HUD airspeed")
    if turn_radius_m is not None:
        kw["turn_radius_m"] = turn_radius_m
        if airspeed:
            kw["airspeed_ms"] = airspeed
    else:
        if params.roll_limit_deg is None or airspeed is None:
            raise OperationError("cannot read the roll limit (ROLL_LIMIT_DEG / LIM_ROLL_CD) or cruise "
                                 "airspeed (AIRSPEED_CRUISE / TRIM_ARSPD_CM): give the turn radius")
        kw.update(airspeed_ms=airspeed, bank_limit_deg=params.roll_limit_deg)
    if "true_airspeed_ms" not in kw:
        tas = measured_true_airspeed(samples, kw["wind_ms"])
        if tas is not None:
            kw["true_airspeed_ms"] = tas
            notes.append(f"times planned at the measured true airspeed {tas:.1f} m/s "
                         f"(ground velocity minus the {'given' if wind.source == 'given' else 'vehicle'} wind)")
    if params.l1_period_s is not None:
        kw.setdefault("l1_period_s", params.l1_period_s)
    if params.l1_damping is not None:
        kw.setdefault("l1_damping", params.l1_damping)
    return kw


def _warm_planner(make_plan, sensor_lat: float, sensor_lon: float, radius_m: float) -> None:
    """One throw-away plan, before anything is timed: the first pass in a process loads the compiled
    solver (about 0.5 s holding the interpreter, which also starves an in-process simulator)."""
    try:
        lon, lat, _ = WGS84.fwd(sensor_lon, sensor_lat, 0.0, 3.0 * radius_m + 500.0)
        make_plan(start_lat=lat, start_lon=lon, start_alt_m=100.0, heading_deg=90.0, airspeed_ms=22.0,
                  bank_limit_deg=45.0, sensor_lat=sensor_lat, sensor_lon=sensor_lon, radius_m=radius_m,
                  loiter_alt_m=100.0, direction="cw", home=(lat, lon, 0.0))
    except (InputError, OperationError, ValueError):
        pass  # the real plan reports what is wrong with the inputs


def _refit(clock, samples, model):
    """The clock fitted on ``samples`` when that works, else ``clock`` as it was."""
    try:
        return fit_clock(samples).with_downlink(model.downlink_min_s)
    except OperationError:
        return clock


def _in_auto(link) -> bool:
    from .link.vehicle import mode_number

    try:
        return link.custom_mode is not None and link.custom_mode == mode_number(link, "AUTO")[0]
    except (InputError, OperationError):
        return False


def fly_to_sensor(link, *, sensor_lat: float, sensor_lon: float, radius_m: float, loiter_alt_m: float,
                  direction: str = "either", turns: float = 1, turn_radius_m: Optional[float] = None,
                  after: str = "loiter", wind_ms: Optional[Sequence[float]] = None,
                  encoding: Optional[str] = None, progress: Optional[ProgressCallback] = None,
                  record_tlog: Optional[str | Path] = None, check: bool = True, until: str = "turns",
                  capture_timeout_s: Optional[float] = None, latency_s: Optional[float] = None,
                  max_replans: int = 3, replan_m: Optional[float] = None, state_window_s: float = 1.0,
                  telemetry_hz: float = 10.0, lead_m: float = 0.0, upload_timeout_s: float = 1.5,
                  retries: int = 5, plan_options: Optional[dict] = None,
                  calibration: str = "auto") -> FlyResult:
    """Plan for a chosen moment, upload + verify, switch at that moment, follow, check (module doc).

    ``wind_ms``: the air's velocity (east, north) m/s; None (default) uses the vehicle's own
    estimate (calm when it sends none); the notes say which. ``until``: ``"capture"`` stops once the
    loiter is captured, ``"turns"`` (default) records the planned turns too. ``capture_timeout_s``:
    vehicle seconds to wait for the capture (default ``max(60, 3 * plan.expected_time_s)``).
    ``latency_s``: the upload + verify time (wall s) to plan the moment for, instead of the measured
    model. ``calibration``: ``"auto"``/``"download"`` (time a download of the vehicle's mission) or
    ``"probe"`` (MISSION_REQUEST_LIST round trips only; ``"upload"`` is taken as ``"download"``).
    ``lead_m``: start the plan this far beyond the predicted pose. ``replan_m`` is ignored (the
    hand-over re-plans whenever the upload misses its moment). ``record_tlog``: .tlog path.
    Raises :class:`~loiterpath.link.LinkError` (upload/verify/switch failures, with
    ``mission_may_be_partial``), :class:`OperationError` for a stale or implausible state or plan
    (nothing is flown then), :class:`InputError` for bad arguments.
    """
    from .link import mission as lmission
    from .link.telemetry import TlogRecorder
    from .mission import make_plan

    if until not in ("capture", "turns"):
        raise InputError(f"until must be 'capture' or 'turns', got {until!r}")
    if calibration not in ("auto", "upload", "download", "probe"):
        raise InputError(f"calibration must be 'auto', 'upload', 'download' or 'probe', got {calibration!r}")
    if not (math.isfinite(lead_m) and lead_m >= 0):
        raise InputError(f"lead_m must be >= 0 m, got {lead_m!r}")
    if isinstance(max_replans, bool) or not isinstance(max_replans, int) or max_replans < 0:
        raise InputError(f"max_replans must be an integer >= 0, got {max_replans!r}")
    if latency_s is not None and not (math.isfinite(latency_s) and latency_s >= 0):
        raise InputError(f"latency_s must be >= 0 s, got {latency_s!r}")

    t_call = time.monotonic()
    notes: list[str] = []
    report_progress = progress or (lambda d, t, w: None)
    recorder = TlogRecorder(link, record_tlog) if record_tlog is not None else None
    _warm_planner(make_plan, sensor_lat, sensor_lon, radius_m)
    observer = Observer(link)
    link.add_listener(observer)
    try:
        # 1. observe: only what the vehicle sends from now on
        report_progress(0, 5, "reading the aircraft's state")
        queued = drain(link)
        observer.forget()
        if queued > 200:
            notes.append(f"{queued} messages queued on the link before the call were discarded")
        t_fresh = time.monotonic()
        cmd_rtts = _set_rates(link, telemetry_hz, notes)
        # 2. model the link (also reads the vehicle's mission, to keep a running hold)
        meas = measure_link(link, cmd_rtts, timeout_s=upload_timeout_s, retries=retries,
                            calibration="probe" if calibration == "probe" or latency_s is not None else "download")
        notes.extend(meas.notes)
        model = meas.model
        if latency_s is not None:
            model = dataclasses.replace(model, given_s=float(latency_s), calibration="given")
        observer.wait_samples(link, 5, after_s=t_fresh, span_s=state_window_s, timeout_s=5.0)
        clock = fit_clock(observer.window(state_window_s)).with_downlink(model.downlink_min_s)
        state = measure_state(observer.window(state_window_s), clock.rate)
        wind = choose_wind(wind_ms, observer.wind_msg)
        notes.append(wind.describe())
        plan_kw = _plan_options(link, state, observer.window(state_window_s), wind, sensor_lat=sensor_lat,
                                sensor_lon=sensor_lon, radius_m=radius_m, loiter_alt_m=loiter_alt_m,
                                direction=direction, turns=turns, after=after, encoding=encoding,
                                turn_radius_m=turn_radius_m, plan_options=plan_options, notes=notes)
        tas = plan_kw.get("true_airspeed_ms")
        in_auto = _in_auto(link)
        current_seq = observer.tracker.mission_seq
        if in_auto:
            # ArduPlane tracks a first waypoint leg from the running mission's target
            plan_kw.setdefault("start_waypoint", True)

        def plan_at(moment: HandoverMoment):
            p = moment.pose
            return make_plan(start_lat=p.lat_deg, start_lon=p.lon_deg, start_alt_m=p.alt_rel_m,
                             heading_deg=p.heading_deg, **plan_kw)

        # 3-4. a draft (warms the planner, measures a planning pass and the item count)
        report_progress(1, 5, "planning for the hand-over moment")
        draft_moment = choose_moment(state, clock, 0.0, now_wall_s=time.monotonic(), hold=None,
                                     airspeed_ms=tas, wind_ms=wind.vector)
        draft = plan_at(draft_moment)
        t0 = time.monotonic()
        draft = plan_at(draft_moment)
        model = dataclasses.replace(model, plan_s=time.monotonic() - t0)
        n_items = len(keep_running_hold(draft.mission, meas.current, current_seq, in_auto).mission.items)

        replans = 0
        prepared = False
        while True:
            # 3. the moment, from the newest state
            drain(link)
            window = observer.window(state_window_s)
            state = measure_state(window, clock.rate)
            check_fresh(state)
            hold = fit_hold(observer.samples[-400:])
            lead = model.plan_s + model.worst_upload_s(n_items) + model.uplink_s
            moment = choose_moment(state, clock, lead, now_wall_s=time.monotonic(), hold=hold, airspeed_ms=tas,
                                   wind_ms=wind.vector, lead_m=lead_m)
            # 4. plan, and refuse what the state cannot justify
            plan = plan_at(moment)
            check_plan(plan, state, moment, sensor_lat=sensor_lat, sensor_lon=sensor_lon)
            handed = keep_running_hold(plan.mission, meas.current, current_seq, in_auto)
            plan = dataclasses.replace(plan, mission=handed.mission)
            n_items = len(handed.mission.items)
            # 5. hand over
            report_progress(2, 5, "uploading and verifying")
            t_up = time.monotonic()
            up = lmission.upload(link, plan.mission, timeout_s=upload_timeout_s, retries=retries,
                                 progress=progress)
            model = model.learn_upload(n_items, time.monotonic() - t_up)
            if not in_auto and not prepared:
                # not flying the mission: setting the item now starts nothing; the mode change will
                t_sc = time.monotonic()
                lmission.set_current(link, handed.first_seq)
                model = dataclasses.replace(model, rtt_cmd_s=min(model.rtt_cmd_s, time.monotonic() - t_sc))
                prepared = True
            # the clock again, on everything seen since the call: the longer baseline sharpens the rate
            clock = _refit(clock, observer.samples, model)
            t_send = send_time(moment.vehicle_s, clock, model.uplink_s)
            if time.monotonic() <= t_send + LATE_TOLERANCE_S:
                break
            late = time.monotonic() - t_send
            if replans >= max_replans:
                raise OperationError(f"the upload missed its hand-over moment {replans + 1} times (last by "
                                     f"{late:.2f} s): the link is slower than it measured; the aircraft flies "
                                     "on as before (the verified mission was not started)")
            replans += 1
            notes.append(f"upload + verify took {time.monotonic() - t_up:.2f} s and missed the moment by "
                         f"{late:.2f} s: planned again for a later one")
        report_progress(3, 5, "waiting for the hand-over moment")
        t_wait = time.monotonic()
        t_send, clock = wait_for_moment(link, observer, moment.vehicle_s, clock, model.uplink_s)
        waited = time.monotonic() - t_wait
        observer.reached.clear()  # from here on, items of the new mission
        switch = dataclasses.replace(switch_now(link, in_auto=in_auto, first_seq=handed.first_seq, clock=clock),
                                     waited_s=waited, planned_send_s=t_send, moment_vehicle_s=moment.vehicle_s)
        # time the activation by the vehicle's own MISSION_CURRENT when it streams it
        wait_for_mc = time.monotonic() + max(0.3, 3.0 / (telemetry_hz * clock.rate))
        active_v = None
        while active_v is None and time.monotonic() < wait_for_mc:
            link.recv(0.02)
            active_v = activation_from_telemetry(observer.mission_current, switch.sent_s, in_auto=in_auto,
                                                 first_seq=handed.first_seq, clock=clock)
        if active_v is not None:
            switch = dataclasses.replace(switch, active_vehicle_s=active_v, active_wall_s=clock.wall_at(active_v),
                                         timed_by="MISSION_CURRENT")
        start_vehicle = switch.active_vehicle_s
        since = state.received_s
        latency = model.latency(n_items, moment.wall_s - since - model.plan_s - model.worst_upload_s(n_items),
                                in_auto)
        latency = dataclasses.replace(latency, total_s=moment.wall_s - since)

        # 6. follow
        report_progress(4, 5, "flying to the sensor")
        loiter_seq = loiter_item_index(plan.mission, sensor_lat, sensor_lon, after=handed.first_seq - 1)
        followed = follow(link, observer, plan, sensor_lat=sensor_lat, sensor_lon=sensor_lon,
                          loiter_seq=loiter_seq, start_vehicle_s=start_vehicle, clock_rate=clock.rate,
                          turns=turns, until=until, capture_timeout_s=capture_timeout_s, progress=progress)
        notes.extend(followed.notes)
    finally:
        link.remove_listener(observer)
        track_path = recorder.close() if recorder is not None else None

    err = start_error(observer.samples, start_vehicle, plan.start_lat, plan.start_lon, plan.start_heading_deg)
    if err is not None:
        notes.append(f"hand-over: the aircraft was {err.distance_m:.1f} m from the plan's start when the mission "
                     f"became active ({err.along_m:+.1f} m along, {err.cross_m:+.1f} m across)")
    if handed.kept_items:
        notes.append(f"the running hold was kept at item {handed.first_seq - 1}; switched to item {handed.first_seq}")
    report = None
    if check:
        try:
            from .check import Track, check_track
        except ImportError:
            notes.append("checker not installed: track not checked")
        else:
            try:
                track = Track.from_messages(observer.positions, source=str(track_path) if track_path else "live")
                report = check_track(plan, track, start_time_s=start_vehicle)
            except InputError as exc:
                notes.append(f"track not checked: {exc}")
    report_progress(5, 5, "done")
    return FlyResult(plan=plan, upload=up, state=state, predicted=moment.pose, latency=latency,
                     actual_latency_s=switch.active_wall_s - state.received_s,
                     prediction_error_m=err.distance_m if err is not None else None,
                     mission_start_vehicle_s=start_vehicle, captured=followed.captured,
                     capture_vehicle_s=followed.capture_vehicle_s, flight_wall_s=followed.flight_wall_s,
                     track_path=track_path, report=report, replans=replans,
                     notes=tuple(notes) + tuple(up.notes), start_error=err, moment=moment, switch=switch,
                     wind=wind, call_wall_s=t_call)


__all__ = ["AircraftState", "FlyResult", "HandoverMoment", "LatencyEstimate", "LinkModel", "PredictedPose",
           "StartError", "WindEstimate", "estimate_latency", "fly_to_sensor", "loiter_item_index",
           "measure_state", "measured_true_airspeed", "mission_round_trip", "on_circle", "predict_pose"]
