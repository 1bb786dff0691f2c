"""Arrival benchmark: time to loiter capture, planned Dubins mission against a naive one.

Per scenario (calm air unless ``--wind``), on the embedded flight model (``SimVehicle`` stepped
directly: no link, so no latency, and deterministic), from the same airborne start (level flight,
or circling the holding point in GUIDED, banked in its turn, as the end-to-end tests start):

* **plan**: ``make_plan`` as ``loiterpath fly`` plans (without link latency): from the pose
  dead-reckoned its default 15 m lead ahead along the current turn, at the measured true airspeed
  (|ground velocity - wind|); its mission flown in AUTO, the track checked with
  ``check_track`` (capture = on the planned circle within max(8 %, 2 m), course within 20 deg of
  the tangent in the planned direction, held 5 s);
* **naive**: a single ``NAV_LOITER_TURNS`` (1 turn, the requested radius commanded as is, the
  plan's direction) at the sensor: what a ground station without a planner would upload. Its
  capture uses the same rule on the circle it actually flies (its median radius after capture).

Columns: ideal = when the plan's own flight meets that capture rule (s; a little before the path's
end, ``end``), flown = the plan's flown time to capture, naive = the naive mission's; x-track RMS
(m) of the transit; R flown/asked (m) and its error (%); arrival = flown / ideal. Targets (calm
air): flown <= naive, x-track RMS < 5 m, |R error| < 3 %, |arrival - 1| < 10 %; a missed target is
marked with ``!``.

    .venv/bin/python benchmarks/bench_arrival.py [--wind E,N] [--speed-check]

``--arduplane [BINARY]`` (default ``$ARDUPLANE``) flies the matrix on real ArduPlane SITL instead
(``tests/sitl/_matrix_support.py``): every scenario in calm air and in the ``--winds`` (speed @
compass direction it comes from, SITL's SIM_WIND_SPD/SIM_WIND_DIR), each with ``fly_to_sensor``
and the naive mission from the same pose, at ``--speedup`` (default 4), ``--jobs`` SITL processes
at once (at most 2). Each flight is appended to ``--rows`` as it lands (JSON lines, with the plan
and the track pickled beside it), then the embedded simulator flies every recorded plan from the
very pose where ArduPlane switched, and one table shows both side by side, against the targets
(captured in the planned direction; transit cross-track RMS <= 5 m, max <= 15 m; flown radius
within 2 %; capture <= 3 s after the plan's capture time; late by no more than the naive mission is
after its own optimum) and the simulator's fidelity (RMS of the cross-track difference <= 2 m,
capture within 1 s). ``--from-rows FILE`` prints the table of an earlier run without flying.

    .venv/bin/python benchmarks/bench_arrival.py --arduplane --winds 5@270,8@270,5@0,8@0 --jobs 2
    .venv/bin/python benchmarks/bench_arrival.py --from-rows /tmp/matrix/rows.jsonl
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "e2e"))

from _e2e_support import ALT_M, HOME, SCENARIOS, SENSOR, SENSOR_FRAME  # noqa: E402

from loiterpath.check import Track, check_track  # noqa: E402
from loiterpath.fly import predict_pose  # noqa: E402
from loiterpath.mission import make_plan  # noqa: E402
from loiterpath.mission.items import MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT, Mission, MissionItem  # noqa: E402
from loiterpath.sim.vehicle import SimVehicle  # noqa: E402

AUTO = 10
GUIDED = 15
#: A hold start circles this long (s) before it is routed, then until back at the hold's north point.
HOLD_SETTLE_S = 40.0
#: ``loiterpath fly``'s default lead (m): the plan starts this far ahead of the predicted pose.
LEAD_M = 15.0


def _vehicle_at_start(sc, wind, settle_s=HOLD_SETTLE_S):
    """A SimVehicle in the scenario's start condition, and the time (s) its recorded flight starts.

    A straight start flies level at cruise from the start pose. A hold start circles the holding
    point in GUIDED (as the end-to-end tests do) for ``settle_s`` and then until it is back at the
    hold circle's north point: it is banked in the hold's turn when the plan is made, as a real
    aircraft would be."""
    if sc.hold_radius_m is None:
        e, n = sc.start_en
        lat, lon = SENSOR_FRAME.to_geodetic(e, n)
        v = SimVehicle(*HOME, airborne=(float(lat), float(lon), ALT_M, sc.heading_deg), wind_ms=wind)
        return v
    e, n = sc.start_en[0], sc.start_en[1] + abs(sc.hold_radius_m) * 1.05 + 10.0
    lat, lon = SENSOR_FRAME.to_geodetic(e, n)
    v = SimVehicle(*HOME, airborne=(float(lat), float(lon), ALT_M, 90.0 if sc.hold_radius_m > 0 else 270.0),
                   wind_ms=wind)
    clat, clon = SENSOR_FRAME.to_geodetic(*sc.start_en)
    v.set_guided_target(float(clat), float(clon), ALT_M, sc.hold_radius_m)
    v.set_mode(GUIDED)
    hx, hy = v.frame.to_local(float(clat), float(clon))
    prev = None
    while True:
        v.step(0.1)
        st = v.state()
        az = math.degrees(math.atan2(st.x_m - hx, st.y_m - hy))  # compass bearing from the hold centre
        if v.time_s >= settle_s and prev is not None and (prev < 0.0) != (az < 0.0) and abs(az - prev) < 90.0:
            return v
        prev = az


def _start_of(v: SimVehicle, wind):
    """(mission start time, lat, lon, alt, compass heading, true airspeed) as ``loiterpath fly``
    plans: the pose dead-reckoned ``LEAD_M`` ahead along the current turn (course rate over the
    last 0.2 s, ground speed held), with no link latency; the true airspeed is |ground velocity -
    wind| (m/s)."""
    st0 = v.state()
    v.step(0.2)
    st = v.state()
    c0 = math.degrees(math.atan2(st0.ve, st0.vn))
    course = math.degrees(math.atan2(st.ve, st.vn)) % 360.0
    rate = ((course - c0 + 180.0) % 360.0 - 180.0) / 0.2
    tas = math.sqrt((st.ve - wind[0]) ** 2 + (st.vn - wind[1]) ** 2 + st.vd ** 2)
    p = predict_pose(st.lat, st.lon, st.rel_alt_m, course, st.groundspeed_ms, rate, LEAD_M / st.groundspeed_ms)
    return v.time_s, p.lat_deg, p.lon_deg, p.alt_rel_m, p.heading_deg, tas


def _fly(v: SimVehicle, mission_items, seconds, dt=0.1):
    """Load ``mission_items`` into ``v``, fly them in AUTO for ``seconds``: the recorded Track."""
    v.load_mission(list(mission_items))
    v.set_current(1)
    v.set_mode(AUTO)
    return Track.from_states(v.run(v.time_s + seconds, dt), source="sim")


def _capture_on_flown_circle(track: Track, direction: str, hold_s: float = 5.0):
    """First time (s since start) the track holds its own flown circle (median radius over the
    last turn) within max(8 %, 5 m), course within 20 deg of the tangent, for ``hold_s``."""
    x, y = SENSOR_FRAME.to_local(track.lat, track.lon)
    r = np.hypot(x, y)
    tail = r[int(len(r) * 0.7):]
    R = float(np.median(tail))
    band = max(0.08 * R, 5.0)
    az = np.degrees(np.arctan2(x, y))  # compass bearing from the centre
    tangent = az + (90.0 if direction == "cw" else -90.0)
    err = (track.heading_deg - tangent + 180.0) % 360.0 - 180.0
    ok = (np.abs(r - R) <= band) & (np.abs(err) <= 20.0)
    t = track.t_s - track.t_s[0]
    since = None
    for i in range(len(t)):
        if ok[i]:
            since = t[i] if since is None else since
            if t[i] - since >= hold_s:
                return since, R
        else:
            since = None
    return None, R


def run(scenarios, wind=(0.0, 0.0)):
    rows = []
    for sc in scenarios:
        w = wind if wind is not None else sc.wind_en
        v = _vehicle_at_start(sc, w)
        t_start, lat, lon, alt, course, tas = _start_of(v, w)
        kw = dict(airspeed_ms=22.0, bank_limit_deg=65.0) if sc.turn_radius_m is None else dict(
            turn_radius_m=sc.turn_radius_m, airspeed_ms=22.0)
        plan = make_plan(start_lat=lat, start_lon=lon, start_alt_m=alt, heading_deg=course,
                         sensor_lat=SENSOR[0], sensor_lon=SENSOR[1], radius_m=sc.radius_m, loiter_alt_m=ALT_M,
                         direction=sc.direction, turns=1, wind_ms=w, home=HOME, true_airspeed_ms=tas, **kw)
        turn_t = 2 * math.pi * plan.circle_radius_m / plan.groundspeed_ms
        secs = plan.expected_time_s * 2.0 + 2.5 * turn_t + 30.0
        track = _fly(v, plan.mission.items, secs)
        rep = check_track(plan, track, start_time_s=t_start)
        lo, tr = rep.metrics.loiter, rep.metrics.transit
        sign = 1.0 if plan.direction == "cw" else -1.0
        naive = Mission((MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2]),
                         MissionItem(MAV_CMD_NAV_LOITER_TURNS, param1=1.0, param3=sign * round(sc.radius_m),
                                     lat_deg=SENSOR[0], lon_deg=SENSOR[1], alt_m=ALT_M),
                         # not part of the naive mission's arrival: keeps it circling (not RTL) so
                         # that its flown radius can be measured
                         MissionItem(MAV_CMD_NAV_LOITER_UNLIM, param3=sign * round(sc.radius_m),
                                     lat_deg=SENSOR[0], lon_deg=SENSOR[1], alt_m=ALT_M)))
        nv = _vehicle_at_start(sc, w)  # deterministic: the same start state
        nv.step(0.2)
        ntrack = _fly(nv, naive.items, max(secs, 240.0))
        ncap, nR = _capture_on_flown_circle(ntrack, plan.direction)
        rows.append(dict(name=sc.name, word=plan.path.word, enc=plan.encoding, ideal=lo.planned_capture_time_s,
                         end=plan.expected_time_s, flown=lo.capture_time_s if lo.captured else None, naive=ncap,
                         rms=tr.xtrack_rms_m, R=lo.radius_mean_m, asked=sc.radius_m, naive_R=nR,
                         passed=rep.passed, failed=rep.failed))
    return rows


def _fmt(v, f="{:.1f}"):
    return "-" if v is None else f.format(v)


def print_table(rows, calm=True, out=sys.stdout):
    out.write(f"{'scenario':30s} {'path':4s} {'enc':9s} {'ideal':>6s} {'end':>6s} {'flown':>7s} {'naive':>7s} "
              f"{'xtRMS':>6s} {'R flown/asked':>14s} {'R err':>7s} {'arrival':>8s} {'naiveR':>7s}  check\n")
    missed = 0
    for r in rows:
        flags = []
        slow = r["flown"] is None or (r["naive"] is not None and r["flown"] > r["naive"])
        xt = r["rms"] > 5.0
        rerr = None if r["R"] is None else 100.0 * (r["R"] - r["asked"]) / r["asked"]
        rbad = rerr is None or abs(rerr) > 3.0
        arr = None if r["flown"] is None else r["flown"] / r["ideal"]
        abad = arr is None or abs(arr - 1.0) > 0.10
        m = lambda bad: "!" if (bad and calm) else " "  # noqa: E731
        missed += sum((slow, xt, rbad, abad)) if calm else 0
        out.write(f"{r['name']:30s} {r['word']:4s} {r['enc']:9s} {r['ideal']:6.1f} {r['end']:6.1f} {_fmt(r['flown']):>6s}{m(slow)} "
                  f"{_fmt(r['naive']):>6s}  {r['rms']:5.1f}{m(xt)} {_fmt(r['R']):>6s}/{r['asked']:<6.0f}  "
                  f"{_fmt(rerr, '{:+.1f}'):>5s}%{m(rbad)} {_fmt(arr, '{:.2f}'):>7s}{m(abad)} {_fmt(r['naive_R']):>7s}  "
                  f"{'pass' if r['passed'] else 'FAIL ' + ','.join(r['failed'])}\n")
    if calm:
        out.write(f"targets missed: {missed} ('!')\n")


# ------------------------------------------------------------------ ArduPlane SITL side by side
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "sitl"))


def _parse_winds(text):
    out = []
    for part in (p for p in text.split(",") if p.strip()):
        try:
            spd, frm = part.split("@")
            out.append((float(spd), float(frm)))
        except ValueError:
            raise SystemExit(f"bench_arrival: --winds takes SPEED@FROM_DEG,..., got {part!r}") from None
    return out


def _fly_arduplane_job(args):
    """One SITL process: the scenarios in one wind (run in a worker process)."""
    binary, instance, speedup, wind, names, rows_path = args
    import _matrix_support as ms

    flights = str(Path(rows_path).with_suffix("")) + "-flights"
    done = []
    with ms.ArduPlaneMatrix(binary, instance, speedup, wind=wind, log=lambda *a: None) as m:
        for sc in [s for s in SCENARIOS if s.name in names]:
            try:
                row = m.row(sc, save_dir=flights)
            except Exception as exc:  # noqa: BLE001 (one failed flight must not lose the others)
                sys.stderr.write(f"{sc.name} (wind {wind}): {exc}\n")
                continue
            ms.save_row(row, Path(rows_path).parent, name=Path(rows_path).name)
            done.append(sc.name)
            sys.stderr.write(f"flown on ArduPlane: {sc.name} wind {wind[0]:g}@{wind[1]:g}\n")
    return done


def fly_arduplane(binary, winds, names, rows_path, speedup=4.0, jobs=1):
    """Fly every scenario in every wind on ArduPlane SITL, ``jobs`` processes at once."""
    import random
    from concurrent.futures import ProcessPoolExecutor

    jobs = max(1, min(int(jobs), 2))
    base = random.Random().randrange(1, 200)
    work = [(str(binary), base + k, speedup, w, names, str(rows_path)) for k, w in enumerate(winds)]
    if jobs == 1:
        for w in work:
            _fly_arduplane_job(w)
        return
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        list(ex.map(_fly_arduplane_job, work))


def side_by_side(rows_path):
    """Rows for the table: each ArduPlane flight with the embedded simulator flying the same plan
    from the same switch pose (``_matrix_support.fly_sim``)."""
    import pickle
    import _matrix_support as ms

    byname = {s.name: s for s in SCENARIOS}
    flights = Path(str(Path(rows_path).with_suffix("")) + "-flights")
    out = []
    for r in ms.load_rows(rows_path):
        key = ms.flight_key(r.name, r.wind_spd_ms, r.wind_from_deg)
        f = flights / f"{key}.pkl"
        sim = diff = None
        if f.is_file():
            b = pickle.load(open(f, "rb"))
            restarts = ()
            tlog = f.with_suffix(".tlog")
            if tlog.is_file():  # ArduPlane restarted the first item when the switch came twice
                starts = ms.item_starts_from_tlog(tlog, ms.first_plan_seq(b["plan"]), b["start_vehicle_s"])
                # (ArduPlane navigates at 10 Hz: a restart takes effect a cycle later at the earliest)
                restarts = tuple(max(0.1, s - starts[0]) for s in starts[1:])
            sim, ser = ms.fly_sim(byname[r.name], b["plan"], b["wind"], restarts_s=restarts,
                                  at=ms.switch_pose(b["series"], b["start_vehicle_s"]))
            diff = ms.xtrack_difference_m(b["series"], b["start_vehicle_s"], ser, r.ideal_s)
        out.append((r, sim, diff))
    return out


def print_side_by_side(triples, out=sys.stdout):
    def f(v, fmt="{:.1f}"):
        return "-" if v is None else fmt.format(v)

    head = (f"{'scenario':30s} {'wind':>6s} {'path':4s} | {'AP rms':>6s} {'max':>5s} {'late':>5s} {'R err':>6s} "
            f"{'naive+':>6s} {'targets':8s} | {'sim rms':>7s} {'max':>5s} {'late':>5s} {'naive+':>6s} | "
            f"{'dXT':>4s} {'dcap':>5s}\n")
    out.write(head)
    names = ("direction", "rms<=5", "max<=15", "R<=2%", "late<=3s", "<=naive")
    met = {k: 0 for k in names}
    for r, s, d in triples:
        t = r.targets()
        for k in names:
            met[k] += bool(t[k])
        marks = "".join("." if t[k] else ("?" if t[k] is None else "x") for k in names)
        rerr = None if r.radius_m is None else 100.0 * (r.radius_m - r.asked_m) / r.asked_m
        dcap = None if (s is None or s.flown_s is None or r.flown_s is None) else s.flown_s - r.flown_s
        wind = "calm" if r.wind_spd_ms == 0 else f"{r.wind_spd_ms:g}@{r.wind_from_deg:g}"
        out.write(f"{r.name:30s} {wind:>6s} {r.word:4s} | {r.rms_m:6.1f} {r.max_m:5.1f} {f(r.late_s):>5s} "
                  f"{f(rerr, '{:+.1f}'):>5s}% {f(r.naive_late_s):>6s} {marks:8s} | "
                  f"{f(None if s is None else s.rms_m):>7s} {f(None if s is None else s.max_m):>5s} "
                  f"{f(None if s is None else s.late_s):>5s} {f(None if s is None else s.naive_late_s):>6s} | "
                  f"{f(d):>4s} {f(dcap, '{:+.1f}'):>5s}\n")
    out.write("targets (ArduPlane), '.' met 'x' missed '?' not measured, in the order: "
              + ", ".join(names) + "\n")
    out.write("met: " + ", ".join(f"{k} {met[k]}/{len(triples)}" for k in names) + "\n")
    out.write("late = flown capture - the plan's capture time (s); naive+ = the naive mission's capture - its "
              "own optimum (s); dXT = RMS (m) of ArduPlane's minus the simulator's cross-track over the "
              "transit; dcap = simulator - ArduPlane capture time (s)\n")


def print_markdown(triples, out=sys.stdout):
    """The side-by-side table as Markdown (docs/sim-fidelity.md)."""
    def f(v, fmt="{:.1f}"):
        return "-" if v is None else fmt.format(v)

    names = ("direction", "rms<=5", "max<=15", "R<=2%", "late<=3s", "<=naive")
    out.write("| scenario | wind | path | ArduPlane RMS / max (m) | late (s) | R err | naive late (s) | targets missed "
              "| simulator RMS / max (m) | late (s) | dXT (m) | dcap (s) |\n|" + "---|" * 12 + "\n")
    for r, s, d in triples:
        t = r.targets()
        missed = ", ".join(k for k in names if t[k] is False) or "none"
        rerr = None if r.radius_m is None else 100.0 * (r.radius_m - r.asked_m) / r.asked_m
        dcap = None if (s is None or s.flown_s is None or r.flown_s is None) else s.flown_s - r.flown_s
        wind = "calm" if r.wind_spd_ms == 0 else f"{r.wind_spd_ms:g} m/s from {r.wind_from_deg:g}"
        out.write(f"| {r.name} | {wind} | {r.word} | {r.rms_m:.1f} / {r.max_m:.1f} | {f(r.late_s)} | "
                  f"{f(rerr, '{:+.1f}')} % | {f(r.naive_late_s)} | {missed} | "
                  f"{f(None if s is None else s.rms_m)} / {f(None if s is None else s.max_m)} | "
                  f"{f(None if s is None else s.late_s)} | {f(d)} | {f(dcap, '{:+.1f}')} |\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 epilog="example: bench_arrival.py --arduplane --winds 5@270,8@0 --jobs 2",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--wind", default=None, metavar="E,N",
                    help="fly every scenario in this wind (m/s); default: calm scenarios in calm air")
    ap.add_argument("--arduplane", nargs="?", const="", default=None, metavar="BINARY",
                    help="fly the matrix on ArduPlane SITL (default binary: $ARDUPLANE) and the embedded "
                         "simulator side by side")
    ap.add_argument("--winds", default="5@270,8@270,5@0,8@0", metavar="SPD@FROM,...",
                    help="winds for --arduplane besides calm air (m/s @ compass deg it comes from); '' for none")
    ap.add_argument("--scenarios", default=None, help="comma-separated scenario names (default: all)")
    ap.add_argument("--speedup", type=float, default=4.0, help="SITL speed-up (default 4)")
    ap.add_argument("--jobs", type=int, default=1, help="SITL processes at once (1 or 2)")
    ap.add_argument("--rows", default="arrival-matrix.jsonl", help="where --arduplane appends its rows")
    ap.add_argument("--from-rows", default=None, metavar="FILE", help="print the side-by-side table of FILE")
    ap.add_argument("--markdown", action="store_true", help="print the side-by-side table as Markdown")
    a = ap.parse_args(argv)
    if a.from_rows is not None or a.arduplane is not None:
        rows_path = Path(a.from_rows or a.rows)
        if a.arduplane is not None:
            from loiterpath.errors import InputError
            from loiterpath.sim.arduplane import check_binary
            try:
                binary = check_binary(a.arduplane or None)
            except InputError as exc:
                sys.stderr.write(f"bench_arrival: {exc}\n")
                return 2
            names = a.scenarios.split(",") if a.scenarios else [s.name for s in SCENARIOS if s.wind_en == (0.0, 0.0)]
            winds = [(0.0, 0.0)] + _parse_winds(a.winds)
            fly_arduplane(binary, winds, names, rows_path, speedup=a.speedup, jobs=a.jobs)
        elif not rows_path.is_file():
            sys.stderr.write(f"bench_arrival: {rows_path} does not exist\n")
            return 2
        triples = side_by_side(rows_path)
        if a.markdown:
            print_markdown(triples)
            return 0
        print(f"ArduPlane SITL and the embedded simulator, same plans from the same poses ({rows_path})")
        print_side_by_side(triples)
        return 0
    if a.wind is None:
        scs = [s for s in SCENARIOS if s.wind_en == (0.0, 0.0)]
        rows = run(scs, (0.0, 0.0))
        print("calm air, embedded flight model (SimVehicle), 1 turn; times in s from the start")
        print_table(rows, calm=True)
    else:
        wind = tuple(float(v) for v in a.wind.split(","))
        rows = run(SCENARIOS, wind)
        print(f"wind {wind} m/s (east, north), embedded flight model, 1 turn")
        print_table(rows, calm=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
