"""The whole job in one call: simulator, takeoff, holding point, route to a sensor, loiter, check.

:func:`run_demo` starts a simulated ArduPlane (the embedded simulator by default, or a user's
ArduPlane SITL binary through :class:`~loiterpath.sim.arduplane.ArduPlaneSITL`), connects with
:mod:`loiterpath.link`, and then does what a ground station would:

1. **takeoff mission**: uploads (and verifies) home, ``NAV_TAKEOFF`` to ``takeoff_alt_m``, a
   ``NAV_WAYPOINT`` to a holding point ``hold_distance_m`` ahead of home and ``NAV_LOITER_UNLIM``
   there; makes item 1 current, switches to AUTO and arms (retrying, bounded, while the pre-arm
   checks refuse, as ArduPlane does for some seconds after boot);
2. **holding**: waits until the aircraft loiters steadily over the holding point (its distance to
   the centre steady within a few metres for ``settle_s`` of vehicle time);
3. **routing**: :func:`loiterpath.fly.fly_to_sensor` (the ``loiterpath fly`` flow: predict the pose,
   plan, upload + verify, switch, follow until the loiter is captured and the turns are flown,
   record the track, check it) to a sensor ``sensor_distance_m`` from the holding point;
4. **outputs** in ``out_dir``: ``mission.waypoints``, ``mission.plan``, ``mission.geojson``,
   ``mission.kml``, ``plan.json``, ``track.tlog`` (the routed flight the check used),
   ``flight.tlog`` (everything from connection on), ``report.json`` and ``report.png`` (when
   matplotlib is installed).

Positions are WGS84 degrees; altitudes metres above home except ``home[2]`` (AMSL); wind is a
velocity (east, north) in m/s (blowing towards). Library code: never prints; progress goes to the
optional ``progress(done, total, what)`` callback.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

from .errors import InputError, OperationError
from .geo import WGS84
from .mission.items import (MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT,
                            MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, Mission, MissionItem)
from .progress import ProgressCallback

log = logging.getLogger(__name__)

#: ArduPilot's SITL home (CMAC, Canberra): lat, lon (deg), alt AMSL (m).
CMAC_HOME = (-35.363262, 149.165237, 584.0)
#: ArduPilot's SITL runway heading at CMAC (deg); the embedded simulator starts facing north.
CMAC_HEADING_DEG = 353.0
DEFAULT_SPEEDUP_EMBEDDED = 20.0
DEFAULT_SPEEDUP_ARDUPLANE = 10.0


@dataclass(frozen=True)
class DemoResult:
    """What :func:`run_demo` did. ``fly`` is the :class:`~loiterpath.fly.FlyResult` of the routed
    flight (its ``report`` the checker's); ``files`` maps a short name to each file written;
    ``takeoff_vehicle_s``/``hold_vehicle_s`` are vehicle times (s since boot) at which the takeoff
    mission started and the holding loiter was found steady; ``wall_s`` the whole demo's wall time;
    ``passed`` is True when the loiter was captured and the check passed."""

    simulator: str
    fly: Any
    files: dict
    hold_lat: float
    hold_lon: float
    sensor_lat: float
    sensor_lon: float
    takeoff_vehicle_s: float
    hold_vehicle_s: float
    wall_s: float
    passed: bool
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def report(self):
        return self.fly.report

    @property
    def plan(self):
        return self.fly.plan

    def summary_lines(self) -> list[str]:
        """A short summary: path, times, transit error, loiter, verdict."""
        plan = self.plan
        rep = self.report
        lines = [f"simulator: {self.simulator}"]
        lines.append(f"path: {plan.path.word}, {plan.expected_length_m:.0f} m, turn radius "
                     f"{plan.turn_radius_m:.0f} m, {len(plan.mission.items)} mission items ({plan.encoding})")
        lo = rep.metrics.loiter if rep is not None else None
        tr = rep.metrics.transit if rep is not None else None
        flown = (lo.capture_time_s if lo is not None and lo.captured else
                 self.fly.capture_vehicle_s if self.fly.captured else None)
        flown_txt = f"{flown:.1f} s" if flown is not None else "not captured"
        planned = lo.planned_capture_time_s if lo is not None else plan.expected_time_s
        ratio = f" (x{flown / planned:.2f})" if flown is not None and planned > 0 else ""
        lines.append(f"time to capture: planned {planned:.1f} s, flown {flown_txt}{ratio}")
        if tr is not None and tr.n_points:
            lines.append(f"transit cross-track: RMS {tr.xtrack_rms_m:.1f} m, max {tr.xtrack_max_m:.1f} m")
        if lo is not None and lo.radius_mean_m is not None:
            lines.append(f"loiter radius: flown {lo.radius_mean_m:.1f} m (planned {plan.circle_radius_m:.1f} m, "
                         f"commanded {plan.commanded_radius_m:g} m), {lo.turns_completed:.2f} turns")
            lines.append(f"direction: flown {lo.direction or '?'}, planned {plan.direction}")
        else:
            lines.append(f"direction: planned {plan.direction}")
        if rep is None:
            lines.append("verdict: NOT CHECKED")
        else:
            failed = f" (failed: {', '.join(rep.failed)})" if rep.failed else ""
            lines.append(f"verdict: {'PASSED' if self.passed else 'FAILED'}{failed}")
        for note in self.notes:
            lines.append(f"note: {note}")
        lines.append(f"wall time: {self.wall_s:.1f} s")
        return lines


def _dest(lat: float, lon: float, bearing_deg: float, dist_m: float) -> tuple[float, float]:
    lon2, lat2, _ = WGS84.fwd(lon, lat, bearing_deg, dist_m)
    return float(lat2), float(lon2)


def _bearing(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    return float(WGS84.inv(lon1, lat1, lon2, lat2)[0]) % 360.0


def _dist(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    return float(WGS84.inv(lon1, lat1, lon2, lat2)[2])


def takeoff_mission(home: Sequence[float], hold_lat: float, hold_lon: float, *, takeoff_alt_m: float = 100.0,
                    hold_alt_m: float = 100.0, hold_radius_m: float = 100.0,
                    takeoff_pitch_deg: float = 15.0) -> Mission:
    """Home, NAV_TAKEOFF to ``takeoff_alt_m``, NAV_WAYPOINT to the holding point, NAV_LOITER_UNLIM
    there (clockwise, ``hold_radius_m`` commanded). ArduPilot convention (item 0 = home)."""
    lat0, lon0, _ = home
    f = MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    items = (
        MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=lat0, lon_deg=lon0, alt_m=float(home[2])),
        MissionItem(MAV_CMD_NAV_TAKEOFF, frame=f, param1=takeoff_pitch_deg, lat_deg=lat0, lon_deg=lon0,
                    alt_m=takeoff_alt_m),
        MissionItem(MAV_CMD_NAV_WAYPOINT, frame=f, lat_deg=hold_lat, lon_deg=hold_lon, alt_m=hold_alt_m),
        MissionItem(MAV_CMD_NAV_LOITER_UNLIM, frame=f, param3=float(hold_radius_m), lat_deg=hold_lat,
                    lon_deg=hold_lon, alt_m=hold_alt_m),
    )
    return Mission(items, autopilot="ardupilot")


def arm_with_retry(link, *, timeout_s: float = 90.0, interval_s: float = 2.0, mode: Optional[str] = None) -> int:
    """Arm, retrying every ``interval_s`` (wall) while the vehicle refuses (pre-arm checks), for at
    most ``timeout_s``; then, with ``mode``, make sure the vehicle is in it. Why: ArduPlane takes the
    RC switch's mode (MANUAL in SITL) when its RC input comes up, which at speed-up 2 came after a
    mode set right after boot: armed in MANUAL, it never took off. Returns the number of attempts;
    raises the last refusal when time runs out."""
    from .link import ArmingRefused, Timeout, arm, set_mode

    deadline = time.monotonic() + timeout_s
    attempts = 0
    while True:
        attempts += 1
        try:
            arm(link)
            if mode is not None:
                set_mode(link, mode)
            return attempts
        except (ArmingRefused, Timeout) as exc:
            if time.monotonic() + interval_s > deadline:
                raise OperationError(f"the vehicle would not arm within {timeout_s:g} s: {exc}") from exc
            log.info("arming refused (attempt %d): %s; retrying", attempts, exc)
            end = time.monotonic() + interval_s
            while time.monotonic() < end:
                link.recv(0.1)


def wait_holding(link, hold_lat: float, hold_lon: float, loiter_seq: int, *, settle_s: float = 12.0,
                 steady_m: float = 4.0, timeout_vehicle_s: float = 400.0, timeout_wall_s: float = 120.0,
                 depart_course_deg: Optional[float] = None, depart_lead_wall_s: float = 0.0,
                 depart_tolerance_deg: float = 15.0,
                 progress: Optional[ProgressCallback] = None) -> float:
    """Follow the takeoff mission until the aircraft loiters steadily over the holding point.

    Steady: the current item is ``loiter_seq`` and, over the last ``settle_s`` of vehicle time, the
    distance to the centre stayed within ``steady_m`` of its mean. With ``depart_course_deg``, then
    wait on the circle until the course will be within ``depart_tolerance_deg`` of it
    ``depart_lead_wall_s`` wall seconds from now (the turn rate and the vehicle clock's rate measured
    on the circle): the moment to hand over so that the new plan starts roughly lined up. Returns the
    vehicle time (s) it was found ready; raises :class:`OperationError` after ``timeout_vehicle_s``
    of vehicle time or ``timeout_wall_s`` of wall time (whichever comes first).
    """
    from .link import TelemetryState

    state = TelemetryState(link.autopilot, link.target_system)
    if link.last_heartbeat is not None:
        state.update(link.last_heartbeat)
    window: list[tuple[float, float]] = []
    t_wall_end = time.monotonic() + timeout_wall_s
    t0 = None
    last_seen = time.monotonic()
    took_off = False
    steady = False
    courses: list[tuple[float, float, float]] = []
    while time.monotonic() < t_wall_end:
        msg = link.recv(0.1)
        if msg is None:
            if time.monotonic() - last_seen > 10.0:
                raise OperationError("lost the vehicle's position telemetry for 10 s while it took off")
            continue
        s = state.update(msg)
        if s is None:
            continue
        last_seen = time.monotonic()
        t0 = s.time_s if t0 is None else t0
        if s.time_s - t0 > timeout_vehicle_s:
            break
        seq = s.mission_seq if s.mission_seq is not None else 0
        if progress is not None:
            what = "taking off" if seq <= 1 else "flying to the holding point" if seq < loiter_seq else "settling"
            progress(min(seq, loiter_seq), loiter_seq + 1, what)
        took_off = took_off or s.alt_rel_m > 10.0
        if seq != loiter_seq:
            window.clear()
            steady = False
            continue
        window.append((s.time_s, _dist(hold_lat, hold_lon, s.lat_deg, s.lon_deg)))
        while window and window[-1][0] - window[0][0] > settle_s:
            window.pop(0)
        if not steady and window[-1][0] - window[0][0] >= settle_s * 0.95 and len(window) >= 5:
            ds = [d for _, d in window]
            mean = sum(ds) / len(ds)
            if max(abs(d - mean) for d in ds) <= steady_m:
                steady = True
        if steady and depart_course_deg is not None:
            courses.append((s.time_s, s.received_s, s.course_deg))
            while courses[-1][0] - courses[0][0] > 4.0:
                courses.pop(0)
            if len(courses) < 5 or courses[-1][0] - courses[0][0] < 2.0:
                continue
            (tv0, tw0, c0), (tv1, tw1, c1) = courses[0], courses[-1]
            rate = ((c1 - c0 + 180.0) % 360.0 - 180.0) / (tv1 - tv0)  # deg per vehicle second
            clock = (tv1 - tv0) / (tw1 - tw0) if tw1 > tw0 else 1.0
            ahead = c1 + rate * depart_lead_wall_s * clock
            if abs((ahead - depart_course_deg + 180.0) % 360.0 - 180.0) > depart_tolerance_deg:
                continue
        if steady:
            if progress is not None:
                progress(loiter_seq + 1, loiter_seq + 1, "holding")
            return s.time_s
    where = "did not take off" if not took_off else "did not settle over the holding point"
    raise OperationError(f"the aircraft {where} in time (vehicle {timeout_vehicle_s:g} s / wall "
                         f"{timeout_wall_s:g} s)")


def _write_outputs(res, out: Path, notes: list[str]) -> dict:
    from . import files

    written: dict[str, Path] = {}
    plan = res.plan
    for key, name in (("waypoints", "mission.waypoints"), ("qgc_plan", "mission.plan"),
                      ("geojson", "mission.geojson"), ("kml", "mission.kml"), ("plan_json", "plan.json")):
        written[key] = Path(files.write(plan, out / name))
    if res.track_path is not None:
        written["track"] = Path(res.track_path)
    if res.report is not None:
        from .check import read_track, write_report

        written["report"] = Path(write_report(res.report, out / "report.json"))
        try:
            from .check.plot import plot_report

            track = read_track(res.track_path) if res.track_path is not None else None
            written["plot"] = Path(plot_report(plan, track, res.report, out / "report.png"))
        except InputError as exc:  # matplotlib not installed
            notes.append(f"report.png not drawn: {exc}")
    return written


def run_demo(out_dir: str | Path = "loiterpath-demo", *, arduplane: Optional[str | Path] = None,
             speedup: Optional[float] = None, direction: str = "either", turns: int = 1, seed: int = 0,
             home: Sequence[float] = CMAC_HOME, radius_m: float = 150.0, loiter_alt_m: float = 100.0,
             takeoff_alt_m: float = 100.0, hold_distance_m: float = 900.0, hold_bearing_deg: Optional[float] = None,
             hold_radius_m: float = 100.0, sensor_distance_m: float = 1500.0, sensor_bearing_deg: float = 100.0,
             wind_ms: Sequence[float] = (0.0, 0.0), instance: Optional[int] = None, depart_lined_up: bool = True,
             progress: Optional[ProgressCallback] = None, fly_options: Optional[dict] = None) -> DemoResult:
    """Run the demo (see the module docstring) and return a :class:`DemoResult`.

    ``arduplane``: path of an ArduPlane SITL binary (None: the embedded simulator). ``speedup``:
    sim seconds per wall second (default 20 embedded, 10 ArduPlane). ``direction``/``turns``: the
    loiter over the sensor. ``seed``: the embedded simulator's seed. ``hold_bearing_deg``: where the
    holding point lies from home (default: the runway heading). ``sensor_bearing_deg``/
    ``sensor_distance_m``: the sensor from the holding point. ``wind_ms``: (east, north) m/s, the
    embedded simulator's steady wind, also given to the planner. ``instance``: SITL instance (default:
    a free one). ``depart_lined_up``: hand over to the routing when the aircraft, circling the hold,
    is about to point at the sensor (False: as soon as the hold is steady). ``fly_options``: extra keyword arguments for :func:`~loiterpath.fly.fly_to_sensor`.

    Raises :class:`InputError` for bad arguments, :class:`OperationError` when the flight could not
    be done (no takeoff, link lost, ...); a flown but failed check is a result with ``passed=False``.
    """
    from .fly import fly_to_sensor
    from .link import TlogRecorder, connect, request_telemetry, set_current, set_mode, upload

    t_start = time.monotonic()
    if direction not in ("cw", "ccw", "either"):
        raise InputError(f"direction must be cw, ccw or either, got {direction!r}")
    if isinstance(turns, bool) or int(turns) != turns or not 1 <= turns <= 255:
        # at least one: the check wants a full turn after the capture (ArduPilot stores whole turns)
        raise InputError(f"turns must be a whole number 1..255, got {turns!r}")
    if speedup is None:
        speedup = DEFAULT_SPEEDUP_ARDUPLANE if arduplane is not None else DEFAULT_SPEEDUP_EMBEDDED
    if not (isinstance(speedup, (int, float)) and math.isfinite(speedup) and speedup > 0):
        raise InputError(f"speedup must be > 0, got {speedup!r}")
    wind = tuple(float(v) for v in wind_ms)
    if len(wind) != 2 or not all(math.isfinite(v) for v in wind):
        raise InputError(f"wind_ms must be (east, north) m/s, got {wind_ms!r}")
    if arduplane is not None and wind != (0.0, 0.0):
        raise InputError("wind_ms is only for the embedded simulator (set SIM_WIND_* on ArduPlane SITL)")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    report = progress or (lambda d, t, w: None)
    home = tuple(float(v) for v in home)
    hold_bearing = (CMAC_HEADING_DEG if arduplane is not None else 0.0) if hold_bearing_deg is None \
        else float(hold_bearing_deg)
    hold_lat, hold_lon = _dest(home[0], home[1], hold_bearing, hold_distance_m)
    sensor_lat, sensor_lon = _dest(hold_lat, hold_lon, sensor_bearing_deg, sensor_distance_m)
    notes: list[str] = []

    sitl = handle = None
    report(0, 1, "starting the simulator")
    if arduplane is not None:
        from .sim.arduplane import ArduPlaneSITL, free_instance

        inst = instance if instance is not None else free_instance()
        sitl = ArduPlaneSITL(binary=arduplane, home=(*home, CMAC_HEADING_DEG), speedup=speedup, instance=inst)
        sitl.start(timeout_s=120.0)
        url = sitl.connection_string
        sim_name = f"ArduPlane SITL {sitl.binary} (speedup {speedup:g})"
    else:
        from .sim import start_simulator

        # The flight model takes the wind as (east, north), like the planner; start_simulator's
        # docstring still says (north, east) (the lead is fixing the wording), so pass it unchanged.
        handle = start_simulator(home=home, speedup=float(speedup), seed=seed, wind_ms=wind)
        url = handle.connection_string
        sim_name = f"embedded simulator (speedup {speedup:g}, seed {seed})"
    try:
        link = connect(url, timeout_s=30.0 if sitl is not None else 10.0)
        try:
            flight_rec = TlogRecorder(link, out / "flight.tlog")
            try:
                refused = request_telemetry(link, 10.0)
                notes.extend(f"telemetry rate not set: {r}" for r in refused)
                report(0, 4, "uploading the takeoff mission")
                mission = takeoff_mission(home, hold_lat, hold_lon, takeoff_alt_m=takeoff_alt_m,
                                          hold_alt_m=loiter_alt_m, hold_radius_m=hold_radius_m)
                upload(link, mission)
                set_current(link, 1)
                set_mode(link, "AUTO")
                arm_with_retry(link, timeout_s=90.0 if sitl is not None else 10.0, mode="AUTO")
                t_takeoff = _vehicle_time(link)
                kw = dict(fly_options or {})
                kw.setdefault("state_window_s", min(1.0, max(0.3, 10.0 / speedup)))
                # hand over when the aircraft, circling the hold, will point at the sensor once the
                # flow has watched it for its state window (a ground station's "leave the hold
                # lined up"): the plan then starts with a short first turn
                t_hold = wait_holding(link, hold_lat, hold_lon, len(mission.items) - 1, progress=progress,
                                      timeout_wall_s=max(60.0, 600.0 / speedup + 30.0),
                                      depart_course_deg=_bearing(hold_lat, hold_lon, sensor_lat, sensor_lon)
                                      if depart_lined_up else None,
                                      depart_lead_wall_s=float(kw["state_window_s"]) + 0.05)
                res = fly_to_sensor(link, sensor_lat=sensor_lat, sensor_lon=sensor_lon, radius_m=radius_m,
                                    loiter_alt_m=loiter_alt_m, direction=direction, turns=int(turns),
                                    wind_ms=wind if arduplane is None else None, progress=progress,
                                    record_tlog=out / "track.tlog",
                                    check=True, until="turns", **kw)
            finally:
                flight_rec.close()
        finally:
            link.close()
    finally:
        if handle is not None:
            handle.stop()
        if sitl is not None:
            sitl.stop()
    notes.extend(res.notes)
    written = _write_outputs(res, out, notes)
    written["flight"] = out / "flight.tlog"
    passed = bool(res.captured and res.report is not None and res.report.passed)
    return DemoResult(simulator=sim_name, fly=res, files=written, hold_lat=hold_lat, hold_lon=hold_lon,
                      sensor_lat=sensor_lat, sensor_lon=sensor_lon, takeoff_vehicle_s=t_takeoff,
                      hold_vehicle_s=t_hold, wall_s=time.monotonic() - t_start, passed=passed,
                      notes=tuple(notes))


def _vehicle_time(link) -> float:
    from .link import wait_sample

    try:
        return wait_sample(link, timeout_s=5.0).time_s
    except OperationError:
        return math.nan


__all__ = ["CMAC_HOME", "DemoResult", "arm_with_retry", "run_demo", "takeoff_mission", "wait_holding"]
