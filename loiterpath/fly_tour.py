"""Fly a data-collection tour from the air: the same hand-over as :func:`loiterpath.fly.fly_to_sensor`,
planning the whole tour (order, directions, exact legs) from the pose at the hand-over moment.

Steps (:mod:`loiterpath.flow`): observe the vehicle, time the link, choose the moment and predict
the pose there, plan the tour from it (:func:`loiterpath.mission.tour_plan.make_tour_plan`; a
draft measures how long that takes, and the moment lies that much further ahead), upload + verify
while the aircraft flies on, switch at the moment, follow until the tour's last item is reached,
check every visit (:func:`loiterpath.check.tour.check_tour`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

from .errors import InputError
from .flow.handover import StartError, Switch, describe_start_error, start_error
from .flow.moment import HandoverMoment
from .flow.observe import Observer
from .flow.sanity import check_start
from .flow.session import FlowOptions, hand_over, observe_vehicle
from .flow.wind import WindEstimate
from .progress import ProgressCallback

#: past the tour's planned time, how long (vehicle s, x the plan) the follow waits for its end
FOLLOW_MARGIN = 1.5


@dataclass(frozen=True)
class TourFlyResult:
    """The outcome of :func:`fly_tour`: the tour as flown (its mission as uploaded), the upload, the
    switch, the moment and the start error, the tour checker's report, the track."""

    tour: Any
    upload: Any
    switch: Switch
    moment: HandoverMoment
    start_error: Optional[StartError]
    report: Any
    completed: bool  # the vehicle reached the tour's last item
    track_path: Optional[Path]
    replans: int
    wind: WindEstimate
    notes: tuple[str, ...] = ()


def _tour_speeds(link, obs, observer, window_s: float, first, turn_radius_m, encoding, notes) -> dict:
    """make_tour_plan's speed, turn and convention arguments, read as a single-sensor flight reads them."""
    from .fly import _plan_options

    kw = _plan_options(link, obs.state, observer.window(window_s), obs.wind, sensor_lat=first.lat,
                       sensor_lon=first.lon, radius_m=first.radius_m, loiter_alt_m=first.alt_m,
                       direction=first.direction, turns=first.turns, after="loiter", encoding=encoding,
                       turn_radius_m=turn_radius_m, plan_options=None, notes=notes)
    keep = ("turn_radius_m", "airspeed_ms", "bank_limit_deg", "autopilot", "encoding", "home", "true_airspeed_ms")
    return {k: kw[k] for k in keep if k in kw and kw[k] is not None}


def _follow_tour(link, observer, tour, start_vehicle_s: float, clock_rate: float, first_seq: int,
                 progress: Optional[ProgressCallback]) -> bool:
    """Read until the vehicle has been on the tour's last item for one lap of its circle, or the
    plan's time x :data:`FOLLOW_MARGIN` + 60 s; True when the last item was reached."""
    last = len(tour.mission.items) - 1
    r = tour.circle_radius_m[-1] if tour.return_to is None else tour.return_to[2]
    lap = 2 * math.pi * r / max(tour.airspeed_ms, 1.0)
    limit_v = tour.time_s * FOLLOW_MARGIN + 60.0
    wall_limit = limit_v / max(clock_rate, 1e-3) + 10.0
    t0 = time.monotonic()
    reached_at = None
    while time.monotonic() - t0 < wall_limit:
        link.recv(0.1)
        for s in observer.take_new():
            if s.time_s < start_vehicle_s:
                continue
            seq = s.mission_seq if s.mission_seq is not None else -1
            if progress is not None:
                progress(min(max(seq - first_seq, 0), last), last, f"flying item {max(seq, 0)}")
            if seq >= last and reached_at is None:
                reached_at = s.time_s
            if reached_at is not None and s.time_s - reached_at >= lap:
                return True
            if s.time_s - start_vehicle_s > limit_v:
                return reached_at is not None
    return reached_at is not None


def fly_tour(link, *, sensors: Sequence[Any], end: str = "hold", return_to: Optional[Sequence[float]] = None,
             method: str = "auto", time_limit_s: Optional[float] = None, turn_radius_m: Optional[float] = None,
             encoding: Optional[str] = None, wind_ms: Optional[Sequence[float]] = None,
             progress: Optional[ProgressCallback] = None, record_tlog: Optional[str | Path] = None,
             check: bool = True, **flow: Any) -> TourFlyResult:
    """Plan the tour over ``sensors`` (:class:`~loiterpath.mission.tour_plan.Sensor`) for the hand-over
    moment, upload + verify, switch at the moment, follow, check. ``end``/``return_to``/``method``/
    ``time_limit_s`` as :func:`~loiterpath.mission.tour_plan.make_tour_plan`; ``flow``: the
    :class:`~loiterpath.flow.session.FlowOptions` fields (``telemetry_hz``, ``state_window_s``,
    ``upload_timeout_s``, ``retries``, ``latency_s``, ``calibration``, ``max_replans``, ``lead_m``).
    Raises as :func:`loiterpath.fly.fly_to_sensor`."""
    from .link.telemetry import TlogRecorder
    from .mission.tour_plan import make_tour_plan

    sensors = list(sensors)
    if not sensors:
        raise InputError("sensors: a tour needs at least one sensor")
    unknown = sorted(set(flow) - set(FlowOptions.__dataclass_fields__))
    if unknown:
        raise InputError(f"fly_tour: unknown option(s) {', '.join(unknown)}")
    opts = FlowOptions(**flow)
    notes: list[str] = []
    recorder = TlogRecorder(link, record_tlog) if record_tlog is not None else None
    observer = Observer(link)
    link.add_listener(observer)
    try:
        obs = observe_vehicle(link, observer, opts, wind_ms, notes)
        kw = _tour_speeds(link, obs, observer, opts.state_window_s, sensors[0], turn_radius_m, encoding, notes)
        # the speed the aircraft is measured to fly predicts the hold; the planner takes the cruise speed
        tas = kw.pop("true_airspeed_ms", None) or kw.get("airspeed_ms")

        def plan_at(moment: HandoverMoment):
            p = moment.pose
            return make_tour_plan(start_lat=p.lat_deg, start_lon=p.lon_deg, start_alt_m=p.alt_rel_m,
                                  heading_deg=p.heading_deg, sensors=sensors, end=end, return_to=return_to,
                                  method=method, time_limit_s=time_limit_s, turning=p.turning, **kw)

        def sane(tour, state, moment) -> None:
            check_start(tour.start[0], tour.start[1], state, moment)

        ho = hand_over(link, observer, obs, opts, plan_at=plan_at, check=sane, airspeed_ms=tas, notes=notes,
                       progress=progress)
        tour, switch = ho.plan, ho.switch
        completed = _follow_tour(link, observer, tour, switch.active_vehicle_s, ho.clock.rate,
                                 ho.handed.first_seq, progress)
        if not completed:
            notes.append("the vehicle did not reach the tour's last item before the follow's time limit")
    finally:
        link.remove_listener(observer)
        track_path = recorder.close() if recorder is not None else None
    err = start_error(observer.samples, switch.active_vehicle_s, tour.start[0], tour.start[1], tour.start[3])
    if err is not None:
        notes.append(describe_start_error(err))
    report = None
    if check:
        from .check import Track
        from .check.tour import check_tour

        try:
            track = Track.from_messages(observer.positions, source=str(track_path) if track_path else "live")
            report = check_tour(tour, track, start_time_s=switch.active_vehicle_s)
        except InputError as exc:
            notes.append(f"track not checked: {exc}")
    return TourFlyResult(tour=tour, upload=ho.upload, switch=switch, moment=ho.moment, start_error=err,
                         report=report, completed=completed, track_path=track_path, replans=ho.replans,
                         wind=obs.wind, notes=tuple(notes) + tuple(ho.upload.notes))


__all__ = ["TourFlyResult", "fly_tour"]
