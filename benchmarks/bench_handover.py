"""Benchmark: the timed hand-over of ``fly_to_sensor``, on every link and machine of issue 14.

Each flight starts from a hold (circling a point in GUIDED, or in AUTO on ArduPlane) or from
straight flight, calls the flow, and records: the checker's verdict, the start error (where the
aircraft was when the new mission became active, against the plan's start), the re-plans, and the
time from the call to the capture. Cells (``--cells``):

- ``busy``: embedded simulator at speed-up 20 with two CPU-bound processes on the 2 cores;
- ``faulty``: speed-up 5 through FaultyRelay, 0.15 s one-way delay + up to 0.2 s jitter + 5 % loss
  (vehicle time);
- ``radio``: real time, 0.1-0.3 s one-way delay, 2 % loss (a 57600-baud telemetry radio);
- ``unread``: a TCP link left unread for ``--unread-s`` (30) s before the call;
- ``arduplane``: real ArduPlane SITL (``$ARDUPLANE`` or ``--arduplane``), holds and straight flight,
  calm and 8 m/s of wind (``SIM_WIND_SPD``), the wind not given (the vehicle's own estimate is used);
- ``naive-sim`` / ``naive-arduplane``: call -> capture of the flow against a naive mission (a single
  ``NAV_LOITER_TURNS`` at the sensor, the same flown circle) uploaded at the call, from the same start.

Targets: every flight passes the checker with a start error <= 5 m; the flow is never slower than naive.

Run: .venv/bin/python benchmarks/bench_handover.py [--cells busy,faulty,...] [--flights N] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

HOME = (-35.363262, 149.165237, 584.0)
GUIDED = 15
START_LIMIT_M = 5.0


@dataclass
class Flight:
    cell: str
    start: str
    ok: bool
    passed: bool
    captured: bool
    start_error_m: Optional[float]
    replans: int
    call_to_capture_s: Optional[float]  # vehicle seconds
    naive_call_to_capture_s: Optional[float] = None
    error: str = ""

    @property
    def good(self) -> bool:
        return (self.ok and self.passed and self.start_error_m is not None
                and self.start_error_m <= START_LIMIT_M)


def _burn(stop) -> None:  # a CPU-bound process
    x = 0
    while not stop.is_set():
        for _ in range(100000):
            x += 1


def _route(k: int) -> tuple[float, float, str]:
    """The k-th sensor: 1.2-1.8 km from the start, at varied bearings; direction alternates."""
    from loiterpath.geo import WGS84

    bearing = (37.0 * k) % 360.0
    dist = 1200.0 + 150.0 * (k % 5)
    lon, lat, _ = WGS84.fwd(HOME[1], HOME[0], bearing, dist)
    return float(lat), float(lon), ("cw", "ccw", "either")[k % 3]


def _settle(link, vehicle_s: float, speedup: float) -> None:
    end = time.monotonic() + vehicle_s / speedup
    while time.monotonic() < end:
        link.recv(0.05)


def _check_failures(res) -> str:
    if res.report is None or res.report.passed:
        return ""
    return "check: " + ", ".join(v.name + (f" ({v.detail})" if v.detail else "")
                                 for v in res.report.verdicts if v.status == "fail")


def _call_to_capture(res) -> Optional[float]:
    if res.capture_vehicle_s is None or res.switch is None:
        return None
    return (res.switch.active_wall_s - res.call_wall_s) * res.state.clock_rate + res.capture_vehicle_s


def _sim_flight(cell: str, k: int, *, speedup: float, relay_profile=None, tcp_unread_s: float = 0.0,
                naive: bool = False) -> Flight:
    from loiterpath import sim
    from loiterpath.fly import fly_to_sensor
    from loiterpath.link import connect
    from loiterpath.testing.relay import FaultyRelay

    start = "hold" if k % 2 == 0 else "straight"
    lat, lon, direction = _route(k)
    listen = "tcp:127.0.0.1:0" if tcp_unread_s > 0 else "udpin:127.0.0.1:0"
    handle = sim.start_simulator(home=HOME, speedup=speedup, listen=listen, seed=k,
                                 airborne=(HOME[0], HOME[1], 100.0, (90.0 * k) % 360.0))
    relay = None
    try:
        if start == "hold":
            with handle.lock:
                handle.vehicle.set_guided_target(HOME[0], HOME[1] + 0.002, 100.0, 120.0 if k % 4 else -120.0)
                handle.vehicle.set_mode(GUIDED)
        url = handle.connection_string
        if relay_profile is not None:
            port = int(url.rsplit(":", 1)[1])
            relay = FaultyRelay(("127.0.0.1", port), relay_profile, seed=k).start()
            url = relay.connection_string
        with connect(url, timeout_s=10) as link:
            if tcp_unread_s > 0:
                _settle(link, 40.0, speedup)
                time.sleep(tcp_unread_s)
            else:
                _settle(link, 40.0 if start == "hold" else 3.0, speedup)
            res = fly_to_sensor(link, sensor_lat=lat, sensor_lon=lon, radius_m=150.0, loiter_alt_m=100.0,
                                direction=direction, turns=1, until="turns")
        err = res.start_error.distance_m if res.start_error else None
        return Flight(cell, start, True, bool(res.report and res.report.passed), res.captured, err, res.replans,
                      _call_to_capture(res), error=_check_failures(res))
    except Exception as exc:  # noqa: BLE001  (a benchmark row, not a crash)
        return Flight(cell, start, False, False, False, None, 0, None, error=f"{type(exc).__name__}: {exc}")
    finally:
        if relay is not None:
            relay.stop()
        handle.stop()


def _naive_capture(link, plan, sensor, t_call_wall: float, clock_rate: float, timeout_s: float) -> Optional[float]:
    """Upload the naive mission now, switch, and return call -> capture (vehicle s)."""
    from loiterpath.flow.follow import CAPTURE_HOLD_S, on_circle
    from loiterpath.flow.observe import Observer
    from loiterpath.link import set_current, set_mode, upload
    from loiterpath.mission.items import (MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT,
                                          Mission, MissionItem)

    r = plan.commanded_radius_m * (1.0 if plan.direction == "cw" else -1.0)
    home = plan.home or HOME
    items = (MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=home[0], lon_deg=home[1], alt_m=home[2]),
             MissionItem(MAV_CMD_NAV_LOITER_TURNS, frame=6, param1=1.0, param3=r, lat_deg=sensor[0],
                         lon_deg=sensor[1], alt_m=plan.loiter_alt_m),
             MissionItem(MAV_CMD_NAV_LOITER_UNLIM, frame=6, param3=r, lat_deg=sensor[0], lon_deg=sensor[1],
                         alt_m=plan.loiter_alt_m))
    obs = Observer(link)
    link.add_listener(obs)
    try:
        upload(link, Mission(items, autopilot="ardupilot"))
        set_current(link, 1)
        t_sw = time.monotonic()
        set_mode(link, "AUTO")
        held = None
        end = time.monotonic() + timeout_s / clock_rate + 5.0
        while time.monotonic() < end:
            link.recv(0.1)
            for s in obs.take_new():
                if s.received_s < t_sw:
                    continue
                if on_circle(s, sensor[0], sensor[1], plan.circle_radius_m, plan.direction):
                    held = s if held is None else held
                    if s.time_s - held.time_s >= CAPTURE_HOLD_S:
                        # vehicle time of the capture since the call
                        return held.time_s - (s.time_s - (s.received_s - t_call_wall) * clock_rate)
                else:
                    held = None
        return None
    finally:
        link.remove_listener(obs)


def _naive_sim(k: int, speedup: float) -> Flight:
    """The flow and the naive mission from the same simulator start (same seed, same staging)."""
    flow = _sim_flight("naive-sim", k, speedup=speedup)
    from loiterpath import sim
    from loiterpath.fly import fly_to_sensor
    from loiterpath.link import connect

    lat, lon, direction = _route(k)
    start = "hold" if k % 2 == 0 else "straight"
    handle = sim.start_simulator(home=HOME, speedup=speedup, seed=k,
                                 airborne=(HOME[0], HOME[1], 100.0, (90.0 * k) % 360.0))
    try:
        if start == "hold":
            with handle.lock:
                handle.vehicle.set_guided_target(HOME[0], HOME[1] + 0.002, 100.0, 120.0 if k % 4 else -120.0)
                handle.vehicle.set_mode(GUIDED)
        with connect(handle.connection_string, timeout_s=10) as link:
            _settle(link, 40.0 if start == "hold" else 3.0, speedup)
            # the same circle as the flow would fly: plan it (not flown) for its commanded radius
            from loiterpath.mission import make_plan
            from loiterpath.link.telemetry import wait_sample
            s = wait_sample(link, timeout_s=5.0)
            t_call = time.monotonic()
            plan = make_plan(start_lat=s.lat_deg, start_lon=s.lon_deg, start_alt_m=100.0, heading_deg=s.course_deg,
                             airspeed_ms=22.0, bank_limit_deg=65.0, sensor_lat=lat, sensor_lon=lon, radius_m=150.0,
                             loiter_alt_m=100.0, direction=direction, home=HOME)
            flow.naive_call_to_capture_s = _naive_capture(link, plan, (lat, lon), t_call, speedup, 300.0)
    finally:
        handle.stop()
    return flow


# ----------------------------------------------------------------------------- ArduPlane
class _ArduPlane:
    """One ArduPlane SITL: airborne once, then each flight staged from a hold or a straight leg."""

    def __init__(self, binary: str, speedup: float, wind_spd: float = 0.0, wind_from: float = 0.0):
        from loiterpath.sim.arduplane import ArduPlaneSITL, free_instance

        self.speedup = speedup
        self.sitl = ArduPlaneSITL(binary=binary, home=(*HOME, 353.0), speedup=speedup, instance=free_instance())
        self.wind = (wind_spd, wind_from)
        self.link = None

    def __enter__(self):
        from loiterpath.demo import arm_with_retry, takeoff_mission
        from loiterpath.link import connect, request_telemetry, set_current, set_mode, upload
        from loiterpath.link.vehicle import set_param

        self.sitl.start(timeout_s=120.0)
        self.link = connect(self.sitl.connection_string, timeout_s=30.0)
        request_telemetry(self.link, 10.0)
        self.hold = (HOME[0] + 0.004, HOME[1] + 0.004)
        upload(self.link, takeoff_mission(HOME, *self.hold))
        set_current(self.link, 1)
        set_mode(self.link, "AUTO")
        arm_with_retry(self.link, timeout_s=120.0, mode="AUTO")
        if self.wind[0] > 0:
            set_param(self.link, "SIM_WIND_DIR", self.wind[1])
            set_param(self.link, "SIM_WIND_SPD", self.wind[0])
        self._wait_holding(3)
        return self

    def __exit__(self, *exc):
        if self.link is not None:
            self.link.close()
        self.sitl.stop()

    def _wait_holding(self, seq: int) -> None:
        from loiterpath.demo import wait_holding

        wait_holding(self.link, self.hold[0], self.hold[1], seq, timeout_wall_s=900.0 / self.speedup + 60.0)

    def stage(self, start: str) -> None:
        """Back to the hold (AUTO, LOITER_UNLIM at item 3); for a straight start, then a long leg."""
        from loiterpath.demo import takeoff_mission
        from loiterpath.link import set_current, set_mode, upload
        from loiterpath.mission.items import MAV_CMD_NAV_WAYPOINT, Mission, MissionItem

        upload(self.link, takeoff_mission(HOME, *self.hold))
        set_current(self.link, 3)
        set_mode(self.link, "AUTO")
        self._wait_holding(3)
        if start == "straight":
            far = (self.hold[0] - 0.03, self.hold[1] + 0.03)
            m = Mission((MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2]),
                         MissionItem(MAV_CMD_NAV_WAYPOINT, frame=6, lat_deg=far[0], lon_deg=far[1], alt_m=100.0)),
                        autopilot="ardupilot")
            upload(self.link, m)
            set_current(self.link, 1)
            _settle(self.link, 25.0, self.speedup)  # turned onto the leg and flying it straight


def _arduplane_flights(binary: str, speedup: float, n: int, winds, naive: bool) -> list[Flight]:
    out = []
    for wind_spd, wind_from in winds:
        label = "arduplane" if not naive else "naive-arduplane"
        label += f" wind {wind_spd:g}" if wind_spd else " calm"
        try:
            out += _arduplane_cell(binary, speedup, n, wind_spd, wind_from, naive, label)
        except Exception as exc:  # noqa: BLE001  (the SITL could not be staged: a row saying so)
            out.append(Flight(label, "-", False, False, False, None, 0, None, error=f"{type(exc).__name__}: {exc}"))
            print(f"  {label}: {exc}", flush=True)
    return out


def _arduplane_cell(binary: str, speedup: float, n: int, wind_spd: float, wind_from: float, naive: bool,
                    label: str) -> list[Flight]:
    from loiterpath.fly import fly_to_sensor

    out = []
    with _ArduPlane(binary, speedup, wind_spd, wind_from) as ap:
        for k in range(n):
            start = "hold" if k % 2 == 0 else "straight"
            lat, lon, direction = _route(k)
            try:
                ap.stage(start)
                res = fly_to_sensor(ap.link, sensor_lat=lat, sensor_lon=lon, radius_m=150.0, loiter_alt_m=100.0,
                                    direction=direction, turns=1, until="turns")
                err = res.start_error.distance_m if res.start_error else None
                f = Flight(label, start, True, bool(res.report and res.report.passed), res.captured, err,
                           res.replans, _call_to_capture(res), error=_check_failures(res))
                if naive:
                    from loiterpath.link.telemetry import wait_sample
                    ap.stage(start)
                    s = wait_sample(ap.link, timeout_s=5.0)
                    t_call = time.monotonic()
                    del s
                    f.naive_call_to_capture_s = _naive_capture(ap.link, res.plan, (lat, lon), t_call,
                                                               res.state.clock_rate, 300.0)
            except Exception as exc:  # noqa: BLE001
                f = Flight(label, start, False, False, False, None, 0, None, error=f"{type(exc).__name__}: {exc}")
            out.append(f)
            print(f"  {f.cell} {f.start}: {'ok' if f.good else 'FAIL'} start {f.start_error_m} "
                  f"capture {f.call_to_capture_s} naive {f.naive_call_to_capture_s} {f.error}", flush=True)
    return out


# ----------------------------------------------------------------------------- table
def _row(cell: str, flights: list[Flight]) -> str:
    good = sum(f.good for f in flights)
    errs = [f.start_error_m for f in flights if f.start_error_m is not None]
    worst = f"{max(errs):.1f}" if errs else "-"
    med = f"{statistics.median(errs):.1f}" if errs else "-"
    replans = sum(f.replans for f in flights)
    gains = [f.naive_call_to_capture_s - f.call_to_capture_s for f in flights
             if f.naive_call_to_capture_s is not None and f.call_to_capture_s is not None]
    gain = (f"{min(gains):+.1f} .. {max(gains):+.1f}" if gains else "-")
    fails = "; ".join(sorted({f.error.split(':')[0].split(' (')[0] or ('check' if not f.passed else 'start')
                              for f in flights if not f.good}))
    return (f"| {cell:<22} | {good:>2}/{len(flights):<2} | {med:>6} | {worst:>6} | {replans:>3} | {gain:>13} | "
            f"{fails or '-'} |")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cells", default="busy,faulty,radio,unread,naive-sim,arduplane,naive-arduplane")
    p.add_argument("--flights", type=int, default=None, help="flights per cell (default: the issue's counts)")
    p.add_argument("--unread-s", type=float, default=30.0)
    p.add_argument("--arduplane", default=os.environ.get("ARDUPLANE"), help="ArduPlane SITL binary")
    p.add_argument("--arduplane-speedup", type=float, default=5.0,
                   help="ArduPlane SITL speed-up (default 5; the brief asks 1-5x for hand-over timing)")
    p.add_argument("--json", default=None, help="also write the flights here")
    args = p.parse_args(argv)
    cells = [c.strip() for c in args.cells.split(",") if c.strip()]
    from loiterpath.testing.relay import FaultProfile

    def n(default: int) -> int:
        return args.flights if args.flights is not None else default

    results: dict[str, list[Flight]] = {}
    for cell in cells:
        t0 = time.monotonic()
        if cell == "busy":
            stop = mp.Event()
            burners = [mp.Process(target=_burn, args=(stop,), daemon=True) for _ in range(2)]
            for b in burners:
                b.start()
            try:
                results[cell] = [_sim_flight(cell, k, speedup=20.0) for k in range(n(20))]
            finally:
                stop.set()
                for b in burners:
                    b.join(5)
        elif cell == "faulty":
            prof = FaultProfile(loss=0.05, delay_s=0.15 / 5, jitter_s=0.2 / 5)
            results[cell] = [_sim_flight(cell, k, speedup=5.0, relay_profile=prof) for k in range(n(20))]
        elif cell == "radio":
            prof = FaultProfile(loss=0.02, delay_s=0.1, jitter_s=0.2)
            results[cell] = [_sim_flight(cell, k, speedup=1.0, relay_profile=prof) for k in range(n(5))]
        elif cell == "unread":
            results[cell] = [_sim_flight(cell, k, speedup=20.0, tcp_unread_s=args.unread_s) for k in range(n(5))]
        elif cell == "naive-sim":
            results[cell] = [_naive_sim(k, 5.0) for k in range(n(6))]
        elif cell in ("arduplane", "naive-arduplane"):
            if not args.arduplane:
                print(f"{cell}: skipped (no ArduPlane binary: --arduplane or ARDUPLANE)")
                continue
            naive = cell == "naive-arduplane"
            winds = [(0.0, 0.0)] if naive else [(0.0, 0.0), (8.0, 250.0)]
            flights = _arduplane_flights(args.arduplane, args.arduplane_speedup,
                                         n(6 if naive else 5), winds, naive)
            for f in flights:
                results.setdefault(f.cell, []).append(f)
            continue
        else:
            print(f"unknown cell {cell!r}")
            return 2
        for f in results.get(cell, []):
            print(f"  {f.cell} {f.start}: {'ok' if f.good else 'FAIL'} start {f.start_error_m} replans {f.replans} "
                  f"capture {f.call_to_capture_s} naive {f.naive_call_to_capture_s} {f.error}", flush=True)
        print(f"{cell}: {time.monotonic() - t0:.0f} s", flush=True)
    print()
    print("| cell                   | good  | start median m | worst m | replans | naive - flow s | failures |")
    print("|---|---|---|---|---|---|---|")
    for cell, flights in results.items():
        print(_row(cell, flights))
    for cell, flights in results.items():
        for f in flights:
            if not f.good:
                print(f"  {cell} {f.start}: passed={f.passed} captured={f.captured} start={f.start_error_m} {f.error}")
    if args.json:
        Path(args.json).write_text(json.dumps({c: [asdict(f) for f in fs] for c, fs in results.items()}, indent=1))
    return 0 if all(f.good for fs in results.values() for f in fs) else 1


if __name__ == "__main__":
    sys.exit(main())
