"""The arrival matrix on real ArduPlane SITL: put the aircraft in a scenario's start condition, fly
the planned route with ``fly_to_sensor`` and the naive single ``NAV_LOITER_TURNS`` from the same
pose, and measure both. Shared by ``benchmarks/bench_arrival.py --arduplane`` and the ``sitl``
tests (tests/sitl/test_flight_matrix.py, test_sim_vs_arduplane.py).

Scenarios are those of ``tests/e2e/_e2e_support.py`` (metres east/north of the sensor, which lies
1.4 km east and north of the CMAC home). One SITL process serves many flights: it takes off once,
then each flight is staged from wherever the last one ended:

* hold start: ``NAV_LOITER_UNLIM`` at the holding point (the scenario's commanded radius and
  sign), settled (distance to the centre steady for 10 s), handed over at the hold circle's north
  point (as the embedded benchmark does);
* straight start: a ``NAV_WAYPOINT`` leg 1.5 km long ending 2.5 km past the start point along the
  scenario heading, handed over a state window before the start point.

The naive mission is switched to where the planned flight started (the first sample within 12 m of
the plan's start, course within 30 deg of it, after the same staging), so both start from the same
pose. Wind: ``SIM_WIND_SPD``/``SIM_WIND_DIR`` (the direction the wind comes from, compass deg), set
at run time; the planner gets the same wind as (east, north) m/s, blowing towards.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

import numpy as np

E2E = Path(__file__).resolve().parents[1] / "e2e"


def wind_en(speed_ms: float, from_deg: float) -> tuple[float, float]:
    """(east, north) m/s of a wind of ``speed_ms`` coming from compass ``from_deg``."""
    a = math.radians(from_deg)
    return (-speed_ms * math.sin(a), -speed_ms * math.cos(a))


@dataclass(frozen=True)
class FlightRow:
    """One scenario flown on one simulator: the planned flight and the naive one (times in s of
    vehicle time from the switch; None = not captured)."""

    name: str
    sim: str
    wind_spd_ms: float
    wind_from_deg: float
    word: str
    direction: str
    planned_direction: str
    ideal_s: float
    end_s: float
    flown_s: Optional[float]
    rms_m: float
    max_m: float
    radius_m: Optional[float]
    asked_m: float
    naive_s: Optional[float]
    naive_ideal_s: Optional[float]
    naive_radius_m: Optional[float]
    passed: bool
    failed: tuple
    speedup: float = 1.0
    notes: tuple = ()

    @property
    def late_s(self) -> Optional[float]:
        return None if self.flown_s is None else self.flown_s - self.ideal_s

    @property
    def naive_late_s(self) -> Optional[float]:
        if self.naive_s is None or self.naive_ideal_s is None:
            return None
        return self.naive_s - self.naive_ideal_s

    def targets(self) -> dict:
        """Per target: True (met), False (missed) or None (not measured)."""
        rerr = None if self.radius_m is None else abs(self.radius_m - self.asked_m) / self.asked_m
        late, nlate = self.late_s, self.naive_late_s
        return {
            "direction": self.flown_s is not None and self.direction == self.planned_direction,
            "rms<=5": self.rms_m <= 5.0,
            "max<=15": self.max_m <= 15.0,
            "R<=2%": None if rerr is None else rerr <= 0.02,
            "late<=3s": None if late is None else late <= 3.0,
            "<=naive": None if (late is None or nlate is None) else late <= nlate + 1e-9,
        }


def flight_key(name: str, wind_spd: float, wind_from: float) -> str:
    return f"{name}-w{wind_spd:g}from{wind_from:g}"


def save_row(row: FlightRow, folder: str | os.PathLike = "/tmp/matrix", name: str = "rows.jsonl") -> Path:
    """Append ``row`` as one JSON line to ``folder/name`` (results kept as they come)."""
    p = Path(folder)
    p.mkdir(parents=True, exist_ok=True)
    out = p / name
    with open(out, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(asdict(row)) + "\n")
    return out


def xtrack_difference_m(ap_series: dict, ap_start_s: float, sim_series: dict, until_s: float) -> float:
    """RMS (m) of ArduPlane's minus the simulator's cross-track error, on a 0.2 s grid from the
    switch to ``until_s`` (s after it; the plan's capture time: the transit)."""
    ta = ap_series["t_s"] - ap_start_s
    ts = sim_series["t_s"] - sim_series["start_s"]
    T = min(until_s, float(ta.max()), float(ts.max()))
    g = np.arange(0.0, T, 0.2)
    d = np.interp(g, ta, ap_series["error_m"]) - np.interp(g, ts, sim_series["error_m"])
    return float(np.sqrt(np.mean(d * d))) if d.size else float("nan")


def load_rows(path: str | os.PathLike) -> list[FlightRow]:
    rows = []
    for line in Path(path).read_text().splitlines():
        if line.strip():
            d = json.loads(line)
            d["failed"] = tuple(d.get("failed", ()))
            d["notes"] = tuple(d.get("notes", ()))
            rows.append(FlightRow(**d))
    return rows


def capture_on_flown_circle(t_s, x_m, y_m, course_deg, direction: str, hold_s: float = 5.0):
    """(first time the track holds its own flown circle, that circle's radius): median radius over
    the last 30 % of the samples; within max(8 %, 5 m), course within 20 deg of the tangent, for
    ``hold_s``. Times as given (s)."""
    r = np.hypot(x_m, y_m)
    R = float(np.median(r[int(len(r) * 0.7):]))
    band = max(0.08 * R, 5.0)
    az = np.degrees(np.arctan2(x_m, y_m))
    tangent = az + (90.0 if direction == "cw" else -90.0)
    err = (np.asarray(course_deg) - tangent + 180.0) % 360.0 - 180.0
    ok = (np.abs(r - R) <= band) & (np.abs(err) <= 20.0)
    since = None
    for i in range(len(t_s)):
        if ok[i]:
            since = t_s[i] if since is None else since
            if t_s[i] - since >= hold_s:
                return float(since), R
        else:
            since = None
    return None, R


def naive_mission(sensor, alt_m: float, radius_m: float, direction: str, home):
    """Home, one ``NAV_LOITER_TURNS`` (1 turn, the asked radius as is) at the sensor, and a
    ``NAV_LOITER_UNLIM`` there (keeps it circling, so that its flown radius can be measured)."""
    from loiterpath.mission.items import (MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM,
                                          MAV_CMD_NAV_WAYPOINT, Mission, MissionItem)

    sign = 1.0 if direction == "cw" else -1.0
    return Mission((MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=home[0], lon_deg=home[1], alt_m=home[2]),
                    MissionItem(MAV_CMD_NAV_LOITER_TURNS, param1=1.0, param3=sign * round(radius_m),
                                lat_deg=sensor[0], lon_deg=sensor[1], alt_m=alt_m),
                    MissionItem(MAV_CMD_NAV_LOITER_UNLIM, param3=sign * round(radius_m),
                                lat_deg=sensor[0], lon_deg=sensor[1], alt_m=alt_m)), autopilot="ardupilot")


def naive_ideal_s(start, sensor, alt_m, radius_m, direction, wind, tas, home) -> Optional[float]:
    """The naive flight's own optimum: the planned capture time of the shortest path from its start
    pose (lat, lon, alt, compass heading) to the circle it flew (``radius_m``), same direction."""
    from loiterpath.check.metrics import planned_capture_time_s
    from loiterpath.mission import make_plan

    try:
        p = make_plan(start_lat=start[0], start_lon=start[1], start_alt_m=start[2], heading_deg=start[3],
                      sensor_lat=sensor[0], sensor_lon=sensor[1], radius_m=radius_m, loiter_alt_m=alt_m,
                      direction=direction, airspeed_ms=22.0, bank_limit_deg=65.0, wind_ms=wind, home=home,
                      true_airspeed_ms=tas)
    except Exception:  # noqa: BLE001 (a diagnostic figure; the row says None)
        return None
    band = max(0.08 * p.circle_radius_m, 5.0)
    return float(planned_capture_time_s(p, band, 20.0))


class ArduPlaneMatrix:
    """One ArduPlane SITL process, airborne, flying scenarios one after another."""

    def __init__(self, binary, instance: int, speedup: float = 4.0, wind=(0.0, 0.0), log=print,
                 fly_options: Optional[dict] = None):
        sys_path = str(E2E)
        import sys
        if sys_path not in sys.path:
            sys.path.insert(0, sys_path)
        import _e2e_support as e2e
        from loiterpath.sim.arduplane import ArduPlaneSITL

        self.e2e = e2e
        self.speedup = float(speedup)
        self.log = log
        self.wind_spd, self.wind_from = float(wind[0]), float(wind[1])
        self.fly_options = dict(fly_options or {})  # extra fly_to_sensor arguments (e.g. lead_m)
        self.sitl = ArduPlaneSITL(binary=binary, home=(*e2e.HOME, 353.0), speedup=speedup, instance=instance)
        self.link = None

    # ------------------------------------------------------------------ life cycle
    def start(self) -> "ArduPlaneMatrix":
        from loiterpath.demo import arm_with_retry
        from loiterpath.link import connect, request_telemetry, set_current, set_mode

        self.sitl.start(timeout_s=120.0)
        self.link = connect(self.sitl.connection_string, timeout_s=30.0)
        request_telemetry(self.link, 10.0)
        from loiterpath.link import request_message_interval
        for name in ("ATTITUDE", "NAV_CONTROLLER_OUTPUT"):  # for the .tlog: roll and item switches
            try:
                request_message_interval(self.link, name, 10.0)
            except Exception:  # noqa: BLE001 (diagnostics only)
                pass
        e = self.e2e
        hold = e.SENSOR_FRAME.to_geodetic(-1400.0 + 300.0, -1400.0 + 300.0)
        from loiterpath.demo import takeoff_mission
        mission = takeoff_mission(e.HOME, float(hold[0]), float(hold[1]), hold_alt_m=e.ALT_M)
        self._upload(mission)
        set_current(self.link, 1)
        set_mode(self.link, "AUTO")
        arm_with_retry(self.link, timeout_s=120.0, mode="AUTO")
        for attempt in range(3):
            try:
                self._wait(lambda s: s.alt_rel_m > 30.0, 120.0, "take off")
                break
            except RuntimeError:
                if attempt == 2:
                    raise
                # seen now and then: still on the ground after 2 min; start the takeoff again
                self._upload(mission)
                set_current(self.link, 1)
                set_mode(self.link, "AUTO")
                arm_with_retry(self.link, timeout_s=60.0, mode="AUTO")
        self._wait(lambda s: s.alt_rel_m > e.ALT_M - 15.0, 300.0, "climb")
        if self.wind_spd > 0:  # once airborne: SITL ramps it in
            self.set_param("SIM_WIND_DIR", self.wind_from)
            self.set_param("SIM_WIND_SPD", self.wind_spd)
        return self

    def stop(self) -> None:
        if self.link is not None:
            try:
                self.link.close()
            except Exception:  # noqa: BLE001
                pass
            self.link = None
        self.sitl.stop()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # ------------------------------------------------------------------ helpers
    @property
    def wind(self) -> tuple[float, float]:
        return wind_en(self.wind_spd, self.wind_from) if self.wind_spd > 0 else (0.0, 0.0)

    def _upload(self, mission) -> None:
        """Upload, retrying while mission storage is not ready (NO_SPACE right after boot)."""
        from loiterpath.link import upload

        for attempt in range(20):
            try:
                upload(self.link, mission)
                return
            except Exception as exc:  # noqa: BLE001
                if "NO_SPACE" not in str(exc) or attempt == 19:
                    raise
                time.sleep(0.5)

    def set_param(self, name: str, value: float) -> None:
        link = self.link
        for _ in range(10):
            link.send(link.mav.param_set_encode(link.target_system, link.target_component, name.encode(),
                                                float(value), 9))
            m = link.recv_match("PARAM_VALUE", 1.0, condition=lambda m: m.param_id == name)
            if m is not None and abs(m.param_value - value) < 1e-3:
                return
        raise RuntimeError(f"could not set {name}")

    def _samples(self, timeout_s: float):
        """Yield TelemetrySamples for up to ``timeout_s`` wall seconds."""
        from loiterpath.link import TelemetryState

        if getattr(self, "_tstate", None) is None:
            self._tstate = TelemetryState(self.link.autopilot, self.link.target_system)
        st = self._tstate
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            msg = self.link.recv(0.1)
            if msg is None:
                continue
            s = st.update(msg)
            if s is not None:
                yield s

    def _wait(self, pred, vehicle_s: float, what: str):
        t0 = None
        last = None
        for s in self._samples(vehicle_s / self.speedup * 3.0 + 60.0):
            last = s
            t0 = s.time_s if t0 is None else t0
            if pred(s):
                return s
            if s.time_s - t0 > vehicle_s:
                break
        where = "" if last is None else (f" (last: {last.alt_rel_m:.0f} m up, mode {last.mode}, "
                                         f"{last.groundspeed_ms:.0f} m/s)")
        raise RuntimeError(f"ArduPlane did not {what} in time{where}")

    # ------------------------------------------------------------------ staging
    def stage(self, sc, depart_lead_s: float = 0.5, straight_along_m: Optional[float] = None):
        """Fly to the scenario's start condition and return when it is time to hand over: a hold
        start at the hold circle's north point, a straight start ``depart_lead_s`` (s of flight)
        before the start point, or once ``straight_along_m`` (m along the heading from the start
        point) when given."""
        from loiterpath.link import set_current
        from loiterpath.mission.items import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT, Mission, MissionItem

        e = self.e2e
        f = 6
        home = tuple(e.HOME)
        hi = MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=home[0], lon_deg=home[1], alt_m=home[2])
        if sc.hold_radius_m is not None:
            clat, clon = e.SENSOR_FRAME.to_geodetic(*sc.start_en)
            m = Mission((hi, MissionItem(MAV_CMD_NAV_LOITER_UNLIM, frame=f, param3=float(sc.hold_radius_m),
                                         lat_deg=float(clat), lon_deg=float(clon), alt_m=e.ALT_M)),
                        autopilot="ardupilot")
            self._upload(m)
            set_current(self.link, 1)
            hx, hy = sc.start_en
            window = []
            settled = False
            prev = None
            t0 = None
            for s in self._samples(600.0 / self.speedup + 120.0):
                x, y = e.SENSOR_FRAME.to_local(s.lat_deg, s.lon_deg)
                d = math.hypot(float(x) - hx, float(y) - hy)
                t0 = s.time_s if t0 is None else t0
                window.append((s.time_s, d))
                while window[-1][0] - window[0][0] > 10.0:
                    window.pop(0)
                if (not settled and s.time_s - t0 > 20.0 and window[-1][0] - window[0][0] >= 9.5
                        and abs(s.alt_rel_m - e.ALT_M) < 5.0):
                    ds = [w[1] for w in window]
                    settled = max(ds) - min(ds) < 6.0
                az = math.degrees(math.atan2(float(x) - hx, float(y) - hy))  # compass bearing from the centre
                if settled and prev is not None and (prev < 0.0) != (az < 0.0) and abs(az - prev) < 90.0:
                    return s
                prev = az
            raise RuntimeError(f"{sc.name}: the hold did not settle")
        # straight: a long leg along the heading through the start point, entered from far behind
        h = math.radians(sc.heading_deg)
        ux, uy = math.sin(h), math.cos(h)
        sx, sy = sc.start_en

        def wp(d):
            lat, lon = e.SENSOR_FRAME.to_geodetic(sx + d * ux, sy + d * uy)
            return MissionItem(MAV_CMD_NAV_WAYPOINT, frame=f, lat_deg=float(lat), lon_deg=float(lon), alt_m=e.ALT_M)

        m = Mission((hi, wp(-2600.0), wp(-1300.0), wp(2500.0)), autopilot="ardupilot")
        for attempt in range(3):
            self._upload(m)
            set_current(self.link, 1)
            for s in self._samples(4000.0 / self.speedup + 120.0):
                x, y = e.SENSOR_FRAME.to_local(s.lat_deg, s.lon_deg)
                along = (float(x) - sx) * ux + (float(y) - sy) * uy
                cross = -(float(x) - sx) * uy + (float(y) - sy) * ux
                goal = -s.groundspeed_ms * (depart_lead_s + 0.3) if straight_along_m is None else straight_along_m
                lined = abs(cross) < 8.0 and abs(((s.course_deg - sc.heading_deg) + 180) % 360 - 180) < 6.0
                on_leg = s.mission_seq == 3  # flying from the -1300 m waypoint to the far one
                if on_leg and goal < along < goal + 60.0 and lined:
                    return s
                if on_leg and along > goal + 60.0:
                    break  # passed the start without being lined up: fly the leg again
            else:
                break
        raise RuntimeError(f"{sc.name}: did not line up on the start leg")

    # ------------------------------------------------------------------ flights
    def fly_plan(self, sc, state_window_s: float = 0.5, tlog=None):
        """Stage and fly ``sc`` with ``fly_to_sensor`` (recording ``tlog`` when given); the FlyResult."""
        from loiterpath.fly import fly_to_sensor

        e = self.e2e
        self.stage(sc, depart_lead_s=state_window_s)
        kw = dict(state_window_s=state_window_s)
        kw.update(self.fly_options)
        if sc.turn_radius_m is not None:
            kw["turn_radius_m"] = sc.turn_radius_m
        return fly_to_sensor(self.link, sensor_lat=e.SENSOR[0], sensor_lon=e.SENSOR[1], radius_m=sc.radius_m,
                             loiter_alt_m=e.ALT_M, direction=sc.direction, turns=1, wind_ms=self.wind,
                             until="turns", record_tlog=tlog, **kw)

    def fly_naive(self, sc, plan, extra_s: float = 40.0):
        """Stage, switch to the naive mission where ``plan`` started; (capture s, its radius, the
        start pose (lat, lon, alt, course), tas)."""
        from loiterpath.fly import measured_true_airspeed
        from loiterpath.link import set_current
        from loiterpath.geo import WGS84

        e = self.e2e
        along = None
        if sc.hold_radius_m is None:
            h = math.radians(sc.heading_deg)
            px, py = e.SENSOR_FRAME.to_local(plan.start_lat, plan.start_lon)
            along = (float(px) - sc.start_en[0]) * math.sin(h) + (float(py) - sc.start_en[1]) * math.cos(h) - 300.0
        self.stage(sc, depart_lead_s=2.0, straight_along_m=along)
        m = naive_mission(e.SENSOR, e.ALT_M, sc.radius_m, plan.direction, tuple(e.HOME))
        self._upload(m)  # the current item keeps flying until set_current
        last = []
        start = None
        for s in self._samples(200.0 / self.speedup + 60.0):
            last = (last + [s])[-5:]
            _, _, d = WGS84.inv(plan.start_lon, plan.start_lat, s.lon_deg, s.lat_deg)
            dc = abs(((s.course_deg - plan.start_heading_deg) + 180) % 360 - 180)
            if d < 12.0 and dc < 30.0:
                start = s
                break
        if start is None:
            raise RuntimeError(f"{sc.name}: the naive flight never passed the plan's start")
        set_current(self.link, 1)
        t0 = start.time_s
        tas = measured_true_airspeed(last, self.wind)
        pose = (start.lat_deg, start.lon_deg, start.alt_rel_m, start.course_deg)
        t, x, y, c = [], [], [], []
        limit = 2.0 * 2 * math.pi * sc.radius_m / 23.0 + 60.0 + extra_s + 2.0 * plan.expected_time_s
        for s in self._samples(limit / self.speedup * 2.0 + 30.0):
            if s.time_s - t0 > limit:
                break
            xx, yy = e.SENSOR_FRAME.to_local(s.lat_deg, s.lon_deg)
            t.append(s.time_s - t0)
            x.append(float(xx))
            y.append(float(yy))
            c.append(s.course_deg)
        cap, R = capture_on_flown_circle(np.array(t), np.array(x), np.array(y), np.array(c), plan.direction)
        return cap, R, pose, tas

    def row(self, sc, *, naive: bool = True, save_dir: Optional[str] = "/tmp/matrix/flights") -> FlightRow:
        """Fly ``sc`` planned and naive; the row. With ``save_dir``, the plan, the fly state and the
        checked track series are pickled there (``flight_key``) for later comparison."""
        tlog = None
        if save_dir:
            Path(save_dir).mkdir(parents=True, exist_ok=True)
            tlog = Path(save_dir) / f"{flight_key(sc.name, self.wind_spd, self.wind_from)}.tlog"
        res = self.fly_plan(sc, tlog=tlog)
        rep = res.report
        plan = res.plan
        if save_dir:
            import pickle
            Path(save_dir).mkdir(parents=True, exist_ok=True)
            ser = rep.metrics.series
            blob = dict(plan=plan, state=res.state, start_vehicle_s=res.mission_start_vehicle_s,
                        series=dict(t_s=ser.t_s, x_m=ser.x_m, y_m=ser.y_m, error_m=ser.error_m, phase=ser.phase),
                        wind=self.wind, speedup=self.speedup)
            with open(Path(save_dir) / f"{flight_key(sc.name, self.wind_spd, self.wind_from)}.pkl", "wb") as fh:
                pickle.dump(blob, fh)
        lo, tr = rep.metrics.loiter, rep.metrics.transit
        ncap = nR = nideal = None
        notes = list(res.notes)
        if naive:
            try:
                ncap, nR, pose, tas = self.fly_naive(sc, plan)
                nideal = naive_ideal_s(pose, self.e2e.SENSOR, self.e2e.ALT_M, nR, plan.direction, self.wind,
                                       tas or 23.5, tuple(self.e2e.HOME))
            except RuntimeError as exc:
                notes.append(f"naive: {exc}")
        return FlightRow(name=sc.name, sim="arduplane", wind_spd_ms=self.wind_spd, wind_from_deg=self.wind_from,
                         word=plan.path.word, direction=str(lo.direction), planned_direction=plan.direction,
                         ideal_s=float(lo.planned_capture_time_s), end_s=float(plan.expected_time_s),
                         flown_s=float(lo.capture_time_s) if lo.captured else None,
                         rms_m=float(tr.xtrack_rms_m), max_m=float(tr.xtrack_max_m),
                         radius_m=None if lo.radius_mean_m is None else float(lo.radius_mean_m),
                         asked_m=float(sc.radius_m), naive_s=ncap, naive_ideal_s=nideal, naive_radius_m=nR,
                         passed=bool(rep.passed), failed=tuple(rep.failed), speedup=self.speedup,
                         notes=tuple(notes))


# ---------------------------------------------------------------------- the same flight, embedded
def sim_at_plan_start(sc, plan, wind, *, model=None, params=None, dt: float = 0.02, at=None):
    """A SimVehicle at ``plan``'s start pose in the scenario's start condition: for a hold start it
    circles the same hold in GUIDED (banked in its turn) until it is at the plan's start (closest
    approach, course within 30 deg); a straight start is placed there, level, on the start heading.
    ``at`` = (lat, lon, compass course) replaces the plan's start (e.g. where ArduPlane was when
    it switched). Returns the vehicle (its clock is the switch time)."""
    import sys
    if str(E2E) not in sys.path:
        sys.path.insert(0, str(E2E))
    import _e2e_support as e2e
    from loiterpath.sim.vehicle import SimVehicle

    GUIDED = 15
    kw = dict(wind_ms=tuple(wind), model=model, params=params)
    lat0, lon0, hdg0 = at if at is not None else (plan.start_lat, plan.start_lon, plan.start_heading_deg)
    if sc.hold_radius_m is None:
        return SimVehicle(*e2e.HOME, airborne=(lat0, lon0, plan.start_alt_m, hdg0), **kw)
    e, n = sc.start_en[0], sc.start_en[1] + abs(sc.hold_radius_m) * 1.05 + 10.0
    lat, lon = e2e.SENSOR_FRAME.to_geodetic(e, n)
    v = SimVehicle(*e2e.HOME, airborne=(float(lat), float(lon), e2e.ALT_M, 90.0 if sc.hold_radius_m > 0 else 270.0),
                   **kw)
    clat, clon = e2e.SENSOR_FRAME.to_geodetic(*sc.start_en)
    v.set_guided_target(float(clat), float(clon), e2e.ALT_M, sc.hold_radius_m)
    v.set_mode(GUIDED)
    px, py = e2e.SENSOR_FRAME.to_local(lat0, lon0)
    prev = None
    while v.time_s < 600.0:
        v.step(dt)
        st = v.state()
        x, y = e2e.SENSOR_FRAME.to_local(st.lat, st.lon)
        d = math.hypot(float(x) - float(px), float(y) - float(py))
        dc = abs(((st.heading_deg - hdg0) + 180.0) % 360.0 - 180.0)
        if v.time_s > 60.0 and dc < 30.0 and d < 30.0:
            if prev is not None and d > prev:
                return v
            prev = d
        else:
            prev = None
    raise RuntimeError(f"{sc.name}: the simulated hold never passed the plan's start")


def switch_pose(series: dict, start_s: float):
    """(lat, lon, compass course) of a recorded series (sensor frame) at vehicle time ``start_s``."""
    import sys
    if str(E2E) not in sys.path:
        sys.path.insert(0, str(E2E))
    import _e2e_support as e2e

    t, x, y = series["t_s"], series["x_m"], series["y_m"]
    xs, ys = float(np.interp(start_s, t, x)), float(np.interp(start_s, t, y))
    x1, y1 = float(np.interp(start_s + 0.5, t, x)), float(np.interp(start_s + 0.5, t, y))
    x0, y0 = float(np.interp(start_s - 0.5, t, x)), float(np.interp(start_s - 0.5, t, y))
    lat, lon = e2e.SENSOR_FRAME.to_geodetic(xs, ys)
    return float(lat), float(lon), math.degrees(math.atan2(x1 - x0, y1 - y0)) % 360.0


def first_plan_seq(plan) -> int:
    """The seq the plan's own items start at: 1, or after the running hold that ``fly`` keeps
    at the front of the mission while it hands over (items beyond the plan's roles)."""
    roles = plan.extra.get("item_roles") if isinstance(plan.extra, dict) else None
    n = len(plan.mission.items)
    return 1 + max(0, n - len(roles)) if roles else 1


def fly_sim(sc, plan, wind, *, model=None, params=None, naive: bool = True, secs: Optional[float] = None,
            at=None, restarts_s=()):
    """Fly ``plan``'s mission on the embedded simulator from its start pose (or ``at``, see
    :func:`sim_at_plan_start`), and the naive mission from the same pose; a FlightRow with
    sim="embedded" and the checked track series. ``restarts_s``: seconds after the switch at which
    the first item is made current again, as ArduPlane saw it (:func:`item_starts_from_tlog`)."""
    import sys
    if str(E2E) not in sys.path:
        sys.path.insert(0, str(E2E))
    import _e2e_support as e2e
    from loiterpath.check import Track, check_track

    AUTO = 10
    turn_t = 2 * math.pi * plan.circle_radius_m / plan.groundspeed_ms
    secs = secs if secs is not None else plan.expected_time_s * 2.0 + 2.5 * turn_t + 30.0
    v = sim_at_plan_start(sc, plan, wind, model=model, params=params, at=at)
    t0 = v.time_s
    v.load_mission(list(plan.mission.items))
    v.set_current(first_plan_seq(plan))
    v.set_mode(AUTO)
    states = []
    for r in sorted(restarts_s):
        states += v.run(t0 + r, 0.02)
        v.set_current(first_plan_seq(plan))
    states += v.run(t0 + secs, 0.1)
    track = Track.from_states(states, source="sim")
    rep = check_track(plan, track, start_time_s=t0)
    lo, tr = rep.metrics.loiter, rep.metrics.transit
    ncap = nR = nideal = None
    if naive:
        nv = sim_at_plan_start(sc, plan, wind, model=model, params=params, at=at)
        nt0 = nv.time_s
        st = nv.state()
        pose = (st.lat, st.lon, st.rel_alt_m, math.degrees(math.atan2(st.ve, st.vn)) % 360.0)
        tas = math.sqrt((st.ve - wind[0]) ** 2 + (st.vn - wind[1]) ** 2)
        nv.load_mission(list(naive_mission(e2e.SENSOR, e2e.ALT_M, sc.radius_m, plan.direction, tuple(e2e.HOME)).items))
        nv.set_current(1)
        nv.set_mode(AUTO)
        sts = nv.run(nt0 + max(secs, 240.0), 0.1)
        t = np.array([s.time_s - nt0 for s in sts])
        xy = [e2e.SENSOR_FRAME.to_local(s.lat, s.lon) for s in sts]
        x = np.array([float(a) for a, _ in xy])
        y = np.array([float(b) for _, b in xy])
        c = np.array([math.degrees(math.atan2(s.ve, s.vn)) % 360.0 for s in sts])
        ncap, nR = capture_on_flown_circle(t, x, y, c, plan.direction)
        nideal = naive_ideal_s(pose, e2e.SENSOR, e2e.ALT_M, nR, plan.direction, tuple(wind), tas, tuple(e2e.HOME))
    ser = rep.metrics.series
    row = FlightRow(name=sc.name, sim="embedded", wind_spd_ms=0.0, wind_from_deg=0.0, word=plan.path.word,
                    direction=str(lo.direction), planned_direction=plan.direction,
                    ideal_s=float(lo.planned_capture_time_s), end_s=float(plan.expected_time_s),
                    flown_s=float(lo.capture_time_s) if lo.captured else None,
                    rms_m=float(tr.xtrack_rms_m), max_m=float(tr.xtrack_max_m),
                    radius_m=None if lo.radius_mean_m is None else float(lo.radius_mean_m),
                    asked_m=float(sc.radius_m), naive_s=ncap, naive_ideal_s=nideal, naive_radius_m=nR,
                    passed=bool(rep.passed), failed=tuple(rep.failed))
    return row, dict(start_s=t0, t_s=ser.t_s, x_m=ser.x_m, y_m=ser.y_m, error_m=ser.error_m, phase=ser.phase)


def free_instance(lo: int = 1, hi: int = 255) -> int:
    """A SITL instance in ``lo..hi`` whose ports are free now (the launcher's picker)."""
    from loiterpath.sim.arduplane import free_instance as pick

    return pick(lo, hi)


def switch_time_from_tlog(tlog, first_seq: int, estimate_s: float, window_s: float = 4.0) -> Optional[float]:
    """Vehicle time (s) at which ArduPlane started the plan's first item, from a .tlog: the first
    NAV_CONTROLLER_OUTPUT after ``estimate_s - window_s`` whose target (wp_dist) jumps while
    MISSION_CURRENT then reports ``first_seq``; else the first MISSION_CURRENT of ``first_seq`` in
    the window (coarser: its stream rate). Times are the latest time_boot_ms seen before each
    message. None when neither is found."""
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(str(tlog))
    t = None
    jumps = []
    prev = None
    cur_t = None
    try:
        while True:
            msg = m.recv_match(type=["ATTITUDE", "GLOBAL_POSITION_INT", "NAV_CONTROLLER_OUTPUT", "MISSION_CURRENT"])
            if msg is None:
                break
            tp = msg.get_type()
            if tp in ("ATTITUDE", "GLOBAL_POSITION_INT"):
                t = msg.time_boot_ms / 1000.0
                continue
            if t is None or t < estimate_s - window_s or t > estimate_s + window_s:
                continue
            if tp == "NAV_CONTROLLER_OUTPUT":
                if prev is not None and abs(msg.wp_dist - prev) > 25.0:
                    jumps.append(t)
                prev = msg.wp_dist
            elif tp == "MISSION_CURRENT" and msg.seq == first_seq and cur_t is None:
                cur_t = t
                break
    finally:
        m.close()
    if cur_t is None:
        return None
    before = [j for j in jumps if j <= cur_t + 0.05]
    return before[-1] if before else cur_t


def item_starts_from_tlog(tlog, seq: int, switch_s: float, window_s: float = 2.0) -> list:
    """Vehicle times (s, from ``switch_s``) at which ArduPlane announced starting item ``seq``
    ("Mission: <seq> ..." STATUSTEXT) within ``window_s`` of the switch: more than one when the
    switch command was acted on twice (each start restarts the item)."""
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(str(tlog))
    t = None
    out = []
    try:
        while True:
            msg = m.recv_match(type=["GLOBAL_POSITION_INT", "ATTITUDE", "STATUSTEXT"])
            if msg is None:
                break
            if msg.get_type() != "STATUSTEXT":
                t = msg.time_boot_ms / 1000.0
                continue
            if t is not None and abs(t - switch_s) <= window_s and msg.text.startswith(f"Mission: {seq} "):
                out.append(t - switch_s)
    finally:
        m.close()
    return out
