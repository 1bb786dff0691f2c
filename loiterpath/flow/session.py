"""The steps every flight shares, from the call to the switch: observe the vehicle, then hand over.

:func:`observe_vehicle` drains what was queued, asks for the telemetry, times the link and fits the
clock and the state. :func:`hand_over` chooses the moment, plans for it (with the caller's
``plan_at``), checks the plan (the caller's ``check``), uploads and verifies, waits and switches,
and times the activation. Single-sensor flights (:func:`loiterpath.fly.fly_to_sensor`) and tours
(:func:`loiterpath.fly_tour.fly_tour`) differ only in what they plan, follow and check.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

from ..errors import OperationError
from ..progress import ProgressCallback
from .handover import (MissionForHandover, Switch, activation_from_telemetry, keep_running_hold, send_time,
                       switch_now, wait_for_moment)
from .linkmodel import LatencyEstimate, LinkModel, measure_link
from .moment import HandoverMoment, choose_moment, fit_hold, retime_moment
from .observe import AircraftState, Observer, VehicleClock, check_fresh, drain, fit_clock, measure_state
from .wind import WindEstimate, choose_wind


@dataclass(frozen=True)
class FlowOptions:
    """How the flow talks to the vehicle (wall seconds unless named otherwise)."""

    telemetry_hz: float = 10.0
    state_window_s: float = 0.5
    upload_timeout_s: float = 1.5
    retries: int = 5
    latency_s: Optional[float] = None   # upload + verify time to plan the moment for (None: measured)
    calibration: str = "auto"           # "auto"/"download"/"upload": a timed download; "probe"
    max_replans: int = 3
    lead_m: float = 0.0


@dataclass(frozen=True)
class Observation:
    """What the flow knows before it plans: the link model, the vehicle's mission (when read), the
    clock, the state, the wind, whether it flies the mission (AUTO) and its current item."""

    model: LinkModel
    current: Any
    clock: VehicleClock
    state: AircraftState
    wind: WindEstimate
    in_auto: bool
    current_seq: Optional[int]


@dataclass(frozen=True)
class HandOver:
    """The verified plan as uploaded, the switch (activation timed), the moment and what it cost."""

    plan: Any
    handed: MissionForHandover
    upload: Any
    switch: Switch
    moment: HandoverMoment
    state: AircraftState
    clock: VehicleClock
    latency: LatencyEstimate
    replans: int


def _set_rates(link, telemetry_hz: float, notes: list) -> list[float]:
    from ..link.vehicle import request_message_interval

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


def _in_auto(link) -> bool:
    from ..errors import InputError
    from ..link.vehicle import mode_number

    try:
        return link.custom_mode is not None and link.custom_mode == mode_number(link, "AUTO")[0]
    except (InputError, OperationError):
        return False


def _refit(clock: VehicleClock, samples: Sequence[Any], model: LinkModel) -> VehicleClock:
    """The clock fitted on ``samples`` when that works, else ``clock`` as it was."""
    try:
        return fit_clock(samples).with_downlink(model.downlink_min_s)
    except OperationError:
        return clock


#: the clock rate's relative standard error the observation waits for, and how long it may wait
RATE_SE_TARGET = 0.015
CLOCK_WINDOW_MAX_S = 4.0


def observe_clock(link, observer: Observer, t_fresh: float) -> VehicleClock:
    """The clock from everything seen since ``t_fresh``, observed longer (up to CLOCK_WINDOW_MAX_S of
    wall time) while its rate is uncertain or the window looks unsteady: on a jittery radio a short
    window cannot pin the rate, and is not a stall. Raises what :func:`fit_clock` raises, at the end."""
    while True:
        seen = [s for s in observer.samples if s.received_s > t_fresh]
        span = seen[-1].received_s - seen[0].received_s if len(seen) >= 2 else 0.0
        try:
            clock = fit_clock(seen)
        except OperationError:
            if span >= CLOCK_WINDOW_MAX_S:
                raise
            clock = None
        if clock is not None and (clock.rate_se <= RATE_SE_TARGET * clock.rate or span >= CLOCK_WINDOW_MAX_S):
            return clock
        observer.wait_samples(link, len(seen) + 3, after_s=t_fresh, timeout_s=5.0)


def observe_vehicle(link, observer: Observer, opts: FlowOptions, wind_ms: Optional[Sequence[float]],
                    notes: list) -> Observation:
    """Step 1-2: only what the vehicle sends from now on; the link timed; clock, state and wind."""
    queued = drain(link)
    observer.forget()
    if queued > 200:
        notes.append(f"{queued} messages queued on the link before the call were discarded")
    t_fresh = time.monotonic()
    cmd_rtts = _set_rates(link, opts.telemetry_hz, notes)
    how = "probe" if opts.calibration == "probe" or opts.latency_s is not None else "download"
    meas = measure_link(link, cmd_rtts, timeout_s=opts.upload_timeout_s, retries=opts.retries, calibration=how)
    notes.extend(meas.notes)
    model = meas.model
    if opts.latency_s is not None:
        model = dataclasses.replace(model, given_s=float(opts.latency_s), calibration="given")
    observer.wait_samples(link, 5, after_s=t_fresh, span_s=opts.state_window_s, timeout_s=5.0)
    clock = observe_clock(link, observer, t_fresh).with_downlink(model.downlink_min_s)
    state = measure_state(observer.window(opts.state_window_s), clock.rate)
    wind = choose_wind(wind_ms, observer.wind_msg)
    notes.append(wind.describe())
    return Observation(model, meas.current, clock, state, wind, _in_auto(link), observer.tracker.mission_seq)


def _retimer(observer: Observer, window_s: float, clock_rate: float, hold, airspeed_ms: Optional[float],
             wind_vector: tuple[float, float], moment: HandoverMoment) -> Callable[[], Optional[float]]:
    """The re-timing :func:`wait_for_moment` calls: the moment at which the newest state says the
    aircraft reaches the plan's start (the moment's pose), or None."""
    def retime() -> Optional[float]:
        state = measure_state(observer.window(window_s), clock_rate)
        return retime_moment(state, hold, airspeed_ms, wind_vector, moment.pose.lat_deg, moment.pose.lon_deg,
                             moment.vehicle_s)
    return retime


def hand_over(link, observer: Observer, obs: Observation, opts: FlowOptions, *,
              plan_at: Callable[[HandoverMoment], Any], check: Callable[[Any, AircraftState, HandoverMoment], None],
              airspeed_ms: Optional[float], notes: list,
              progress: Optional[ProgressCallback] = None) -> HandOver:
    """Steps 3-5 (module doc). ``plan_at(moment)`` returns a plan with a ``mission``; ``check(plan,
    state, moment)`` raises for a plan not to fly. Raises :class:`OperationError` when the upload
    misses its moment ``max_replans + 1`` times (the aircraft flies on as before)."""
    from ..link import mission as lmission

    report = progress or (lambda d, t, w: None)
    model, clock, state, wind = obs.model, obs.clock, obs.state, obs.wind
    # a draft: measures a planning pass and the item count
    report(1, 5, "planning for the hand-over moment")
    draft_moment = choose_moment(state, clock, 0.0, now_wall_s=time.monotonic(), hold=None,
                                 airspeed_ms=airspeed_ms, wind_ms=wind.vector)
    t0 = time.monotonic()
    draft = plan_at(draft_moment)
    model = dataclasses.replace(model, plan_s=time.monotonic() - t0)
    n_items = len(keep_running_hold(draft.mission, obs.current, obs.current_seq, obs.in_auto).mission.items)
    replans = 0
    prepared = False
    while True:
        drain(link)
        state = measure_state(observer.window(opts.state_window_s), clock.rate)
        check_fresh(state)
        hold = fit_hold(observer.samples[-400:])
        lead = model.plan_s + model.worst_upload_s(n_items) + model.uplink_s
        moment = choose_moment(state, clock, lead, now_wall_s=time.monotonic(), hold=hold, airspeed_ms=airspeed_ms,
                               wind_ms=wind.vector, lead_m=opts.lead_m)
        plan = plan_at(moment)
        check(plan, state, moment)
        handed = keep_running_hold(plan.mission, obs.current, obs.current_seq, obs.in_auto)
        plan = dataclasses.replace(plan, mission=handed.mission)
        n_items = len(handed.mission.items)
        report(2, 5, "uploading and verifying")
        t_up = time.monotonic()
        up = lmission.upload(link, plan.mission, timeout_s=opts.upload_timeout_s, retries=opts.retries,
                             progress=progress)
        t_verified = time.monotonic()
        model = model.learn_upload(n_items, t_verified - t_up)
        if not obs.in_auto and not prepared:
            # not flying the mission: setting the item now starts nothing; the mode change will
            t_sc = time.monotonic()
            lmission.set_current(link, handed.first_seq)
            model = dataclasses.replace(model, rtt_cmd_s=min(model.rtt_cmd_s, time.monotonic() - t_sc))
            prepared = True
        # the clock again, on everything seen since the call: the longer baseline sharpens the rate
        clock = _refit(clock, observer.samples, model)
        t_send = send_time(moment.vehicle_s, clock, model.uplink_s)
        missed = time.monotonic() > t_send
        if not missed:
            report(3, 5, "waiting for the hand-over moment")
            t_wait = time.monotonic()
            retime = _retimer(observer, opts.state_window_s, clock.rate, hold, airspeed_ms, wind.vector, moment)
            t_send, clock, missed, aimed_s = wait_for_moment(link, observer, moment.vehicle_s, clock,
                                                             model.uplink_s, retime=retime)
            waited = time.monotonic() - t_wait
            if not missed:
                break
        late = time.monotonic() - t_send
        if replans >= opts.max_replans:
            raise OperationError(f"the upload missed its hand-over moment {replans + 1} times (last by "
                                 f"{late:.2f} s): the link is slower than it measured; the aircraft flies "
                                 "on as before (the verified mission was not started)")
        replans += 1
        notes.append(f"upload + verify took {t_verified - t_up:.2f} s and the moment was missed by "
                     f"{late:.2f} s: planned again for a later one")
    observer.reached.clear()  # from here on, items of the new mission
    switch = dataclasses.replace(switch_now(link, in_auto=obs.in_auto, first_seq=handed.first_seq, clock=clock,
                                            rtt_s=model.rtt_cmd_s, mission_current=observer.mission_current),
                                 waited_s=waited, planned_send_s=t_send, moment_vehicle_s=aimed_s)
    if abs(aimed_s - moment.vehicle_s) >= 0.01:
        notes.append(f"switch re-timed by {aimed_s - moment.vehicle_s:+.2f} s (vehicle) on the newest telemetry: "
                     "when the aircraft was predicted at the plan's start")
    # the activation by the vehicle's own MISSION_CURRENT when it streams it
    until = time.monotonic() + max(0.3, 3.0 / (opts.telemetry_hz * clock.rate))
    active_v = None
    while active_v is None and time.monotonic() < until:
        link.recv(0.02)
        active_v = activation_from_telemetry(observer.mission_current, switch.sent_s, in_auto=obs.in_auto,
                                             first_seq=handed.first_seq, clock=clock)
    if active_v is not None:
        switch = dataclasses.replace(switch, active_vehicle_s=active_v, active_wall_s=clock.wall_at(active_v),
                                     timed_by="MISSION_CURRENT")
    latency = dataclasses.replace(model.latency(n_items, 0.0, obs.in_auto), total_s=moment.wall_s - state.received_s)
    if handed.kept_items:
        notes.append(f"the running hold was kept at item {handed.first_seq - 1}; switched to item {handed.first_seq}")
    return HandOver(plan, handed, up, switch, moment, state, clock, latency, replans)
