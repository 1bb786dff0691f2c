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
from .flow.handover import StartError, Switch, describe_start_error, start_error
from .flow.linkmodel import LatencyEstimate, LinkModel, estimate_latency, mission_round_trip
from .flow.moment import HandoverMoment, PredictedPose, predict_pose
from .flow.observe import AircraftState, Observer, measure_state, measured_true_airspeed
from .flow.sanity import check_plan
from .flow.session import FlowOptions, hand_over, observe_vehicle
from .flow.wind import WindEstimate
from .progress import ProgressCallback

log = logging.getLogger(__name__)

_hold_follows = hold_follows  # the name the tests and older callers use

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
        kw.update(airspeed_ms=airspeed, bank_limit_deg=params.roll_limit_deg, roll_limit_deg=params.roll_limit_deg)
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


def fly_to_sensor(link, *, sensor_lat: float, sensor_lon: float, radius_m: float, loiter_alt_m: float,
                  direction: str = "either", turns: float = 1, turn_radius_m: Optional[float] = None,
                  after: str = "loiter", wind_ms: Optional[Sequence[float]] = None,
                  encoding: Optional[str] = None, progress: Optional[ProgressCallback] = None,
                  record_tlog: Optional[str | Path] = None, check: bool = True, until: str = "turns",
                  capture_timeout_s: Optional[float] = None, latency_s: Optional[float] = None,
                  max_replans: int = 3, replan_m: Optional[float] = None, state_window_s: float = 0.5,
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
    opts = FlowOptions(telemetry_hz=telemetry_hz, state_window_s=state_window_s, upload_timeout_s=upload_timeout_s,
                       retries=retries, latency_s=latency_s, calibration=calibration, max_replans=max_replans,
                       lead_m=lead_m)
    report_progress = progress or (lambda d, t, w: None)
    recorder = TlogRecorder(link, record_tlog) if record_tlog is not None else None
    _warm_planner(make_plan, sensor_lat, sensor_lon, radius_m)
    observer = Observer(link)
    link.add_listener(observer)
    try:
        report_progress(0, 5, "reading the aircraft's state")
        obs = observe_vehicle(link, observer, opts, wind_ms, notes)
        plan_kw = _plan_options(link, obs.state, observer.window(state_window_s), obs.wind, sensor_lat=sensor_lat,
                                sensor_lon=sensor_lon, radius_m=radius_m, loiter_alt_m=loiter_alt_m,
                                direction=direction, turns=turns, after=after, encoding=encoding,
                                turn_radius_m=turn_radius_m, plan_options=plan_options, notes=notes)
        if obs.in_auto:
            # ArduPlane tracks a first waypoint leg from the running mission's target
            plan_kw.setdefault("start_waypoint", True)

        def plan_at(moment: HandoverMoment):
            p = moment.pose
            return make_plan(start_lat=p.lat_deg, start_lon=p.lon_deg, start_alt_m=p.alt_rel_m,
                             heading_deg=p.heading_deg, turning=p.turning, **plan_kw)

        def sane(plan, state, moment) -> None:
            check_plan(plan, state, moment, sensor_lat=sensor_lat, sensor_lon=sensor_lon)

        ho = hand_over(link, observer, obs, opts, plan_at=plan_at, check=sane,
                       airspeed_ms=plan_kw.get("true_airspeed_ms"), notes=notes, progress=progress)
        plan, switch = ho.plan, ho.switch
        start_vehicle = switch.active_vehicle_s
        report_progress(4, 5, "flying to the sensor")
        loiter_seq = loiter_item_index(plan.mission, sensor_lat, sensor_lon, after=ho.handed.first_seq - 1)
        followed = follow(link, observer, plan, sensor_lat=sensor_lat, sensor_lon=sensor_lon,
                          loiter_seq=loiter_seq, start_vehicle_s=start_vehicle, clock_rate=ho.clock.rate,
                          turns=turns, until=until, capture_timeout_s=capture_timeout_s, progress=progress)
        notes.extend(followed.notes)
    finally:
        link.remove_listener(observer)
        track_path = recorder.close() if recorder is not None else None

    err = start_error(observer.samples, start_vehicle, plan.start_lat, plan.start_lon, plan.start_heading_deg)
    if err is not None:
        notes.append(describe_start_error(err))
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
    return FlyResult(plan=plan, upload=ho.upload, state=ho.state, predicted=ho.moment.pose, latency=ho.latency,
                     actual_latency_s=switch.active_wall_s - ho.state.received_s,
                     prediction_error_m=err.distance_m if err is not None else None,
                     mission_start_vehicle_s=start_vehicle, captured=followed.captured,
                     capture_vehicle_s=followed.capture_vehicle_s, flight_wall_s=followed.flight_wall_s,
                     track_path=track_path, report=report, replans=ho.replans,
                     notes=tuple(notes) + tuple(ho.upload.notes), start_error=err, moment=ho.moment, switch=switch,
                     wind=obs.wind, call_wall_s=t_call)


__all__ = ["AircraftState", "FlyResult", "HandoverMoment", "LatencyEstimate", "LinkModel", "PredictedPose",
           "StartError", "WindEstimate", "estimate_latency", "fly_to_sensor", "loiter_item_index",
           "measure_state", "measured_true_airspeed", "mission_round_trip", "on_circle", "predict_pose"]
