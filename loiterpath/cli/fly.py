"""``loiterpath fly``: route the aircraft to a loiter over a sensor, verified, flown and checked."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from ..errors import InputError
from ..progress import TerminalProgress
from ._args import comma_floats, lat_lon
from ._link_args import add_link_arguments, vehicle_session


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "fly", help="plan from the aircraft's predicted pose, upload, verify, fly to the sensor and check",
        description="Read the aircraft's fresh state and the autopilot's wind, choose a hand-over moment "
                    "far enough ahead to cover the measured upload + verify time, plan the shortest flyable "
                    "path from the pose the aircraft will have then, upload and verify it while the aircraft "
                    "flies on undisturbed, switch at that moment, follow until the loiter is captured, "
                    "record the track and check it.",
        epilog="examples:\n  loiterpath fly --connect udpin:127.0.0.1:14550 --sensor -35.35,149.17 "
               "--radius 120 --alt 100 --direction cw --turns 2 --out flight1\n"
               "  loiterpath fly --connect udpin:127.0.0.1:14550 --sensors sensors.csv --out tour1   (a tour)",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    add_link_arguments(p)
    p.add_argument("--sensor", metavar="LAT,LON",
                   help="sensor position (degrees; negative values are fine)")
    p.add_argument("--radius", type=float, metavar="M", help="loiter circle radius to fly (m)")
    p.add_argument("--alt", type=float, metavar="M",
                   help="loiter altitude above home (m); with --sensors, for the rows that have no alt_m")
    p.add_argument("--sensors", metavar="CSV",
                   help="fly a tour over these sensors instead (the CSV of loiterpath tour: lat,lon,radius_m"
                        "[,turns,direction,alt_m])")
    p.add_argument("--end", choices=("hold", "return"), default="hold",
                   help="with --sensors: after the last sensor, hold there or return (default hold)")
    p.add_argument("--return-to", metavar="LAT,LON", help="with --end return: where to (default: the start)")
    p.add_argument("--return-radius", type=float, default=150.0, metavar="M",
                   help="with --end return: the circle flown there (m, default 150)")
    p.add_argument("--direction", choices=("cw", "ccw", "either"), default="either",
                   help="loiter direction (default: the shorter path)")
    p.add_argument("--turns", type=float, default=1.0, metavar="N", help="turns of the loiter (default 1)")
    p.add_argument("--turn-radius", type=float, default=None, metavar="M",
                   help="path turn radius (m); default from the vehicle's roll limit and cruise airspeed")
    p.add_argument("--wind", default=None, metavar="E,N",
                   help="wind velocity east,north (m/s) to plan for (default: the autopilot's own estimate)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="folder for the plan, mission files, track (.tlog) and report (created if needed)")
    p.add_argument("--until", choices=("capture", "turns"), default="turns",
                   help="follow until the loiter is captured, or until the planned turns are flown (default)")
    p.add_argument("--capture-timeout", type=float, default=None, metavar="S",
                   help="vehicle seconds to wait for the capture (default max(60, 3 x planned time))")
    p.add_argument("--latency", type=float, default=None, metavar="S",
                   help="plan the hand-over moment this far ahead for the upload + verify (s) instead of "
                        "measuring the link")
    p.add_argument("--calibration", choices=("auto", "upload", "download", "probe"), default="auto",
                   help="how the link is timed before the upload: a timed download of the vehicle's mission "
                        "(auto, download, upload: the default) or round-trip probes only")
    p.add_argument("--no-check", action="store_true", help="do not run the track checker")
    p.set_defaults(func=run)


def _print_tail(res, written) -> None:
    """The notes, the checker's summary and the files written, as every flight ends."""
    for note in res.notes:
        print(f"note: {note}")
    if res.report is not None:
        print(res.report.summary_text())
    for p in written + ([res.track_path] if res.track_path else []):
        print(f"wrote {p}")


def _common(args):
    """The wind, and the options every flight shares, checked before connecting; the --out folder."""
    wind = None
    if args.wind is not None:
        try:
            wind = comma_floats(args.wind)
            assert len(wind) == 2 and all(math.isfinite(v) for v in wind)
        except (ValueError, AssertionError):
            raise InputError(f"--wind must be E,N in m/s, got {args.wind!r}") from None
    for option, v, low in (("--turn-radius", args.turn_radius, "> 0 m"),
                           ("--capture-timeout", args.capture_timeout, "> 0 s"),
                           ("--latency", args.latency, ">= 0 s")):
        if v is not None and not (math.isfinite(v) and (v > 0 or (v == 0 and low.startswith(">=")))):
            raise InputError(f"{option} must be {low}, got {v:g}")
    out = Path(args.out) if args.out else None
    if out is not None:
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out}: exists and is not a folder")
        base = next(p for p in (out, *out.parents) if p.exists())
        if not os.access(base, os.W_OK | os.X_OK):
            raise InputError(f"--out {out}: {base} is not writable")
    return wind, out


def _run_tour(args) -> int:
    from ..fly_tour import fly_tour
    from ..geo import check_lat_lon
    from ..tour.export import write_tour
    from ..tour.sensors_csv import read_sensors

    if args.alt is not None and not math.isfinite(args.alt):
        raise InputError("--alt must be a finite number")
    sensors = read_sensors(args.sensors, default_alt_m=args.alt if args.alt is not None else 100.0)
    ret = None
    if args.end == "return":
        if not (math.isfinite(args.return_radius) and args.return_radius > 0):
            raise InputError(f"--return-radius must be > 0 m, got {args.return_radius}")
        if args.return_to is not None:
            rlat, rlon = lat_lon(args.return_to, "--return-to")
            check_lat_lon(rlat, rlon, "--return-to")
            ret = (rlat, rlon, args.return_radius)
    wind, out = _common(args)
    bar = TerminalProgress(quiet=args.quiet)
    with vehicle_session(args, bar, mission_touched=True) as link:
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
        res = fly_tour(link, sensors=sensors, end=args.end, return_to=ret, turn_radius_m=args.turn_radius,
                       wind_ms=wind, progress=bar, record_tlog=(out / "track.tlog") if out else None,
                       check=not args.no_check, latency_s=args.latency, calibration=args.calibration)
    written = []
    if out is not None:
        written += write_tour(res.tour, [out / "tour.json", out / "mission.waypoints", out / "mission.plan"])
        if res.report is not None:
            from ..check.tour import write_tour_report
            written.append(write_tour_report(res.report, out / "report.json"))
    tour = res.tour
    print(f"tour: {len(tour.order)} sensors, {tour.length_m:.0f} m, {len(tour.mission.items)} items, "
          f"{'proven optimal' if tour.proven else tour.method}; upload verified, {res.replans} re-plan(s)")
    if res.start_error is not None:
        e = res.start_error
        print(f"start: {e.distance_m:.1f} m from the plan's start when the mission became active")
    print("tour completed" if res.completed else "tour NOT completed before the follow's time limit")
    _print_tail(res, written)
    return 0 if res.completed and (res.report is None or res.report.passed) else 1


def run(args) -> int:
    from .. import files
    from ..fly import fly_to_sensor

    if args.sensors is not None:
        if args.sensor is not None or args.radius is not None:
            raise InputError("give --sensors CSV (a tour) or --sensor LAT,LON with --radius, not both")
        return _run_tour(args)
    missing = [o for o, v in (("--sensor", args.sensor), ("--radius", args.radius), ("--alt", args.alt)) if v is None]
    if missing:
        raise InputError(f"missing {', '.join(missing)}: give --sensor LAT,LON with --radius and --alt "
                         "(or --sensors CSV for a tour)")
    lat, lon = lat_lon(args.sensor, "--sensor")
    for name in ("radius", "alt", "turns"):
        v = getattr(args, name)
        if not math.isfinite(v):
            raise InputError(f"--{name} must be a finite number")
    if args.radius <= 0:
        raise InputError(f"--radius must be > 0 m, got {args.radius:g}")
    if args.turns < 0:
        raise InputError(f"--turns must be >= 0, got {args.turns:g}")
    wind, out = _common(args)
    bar = TerminalProgress(quiet=args.quiet)
    with vehicle_session(args, bar, mission_touched=True) as link:
        if out is not None:  # created once connected: a failed connection leaves nothing behind
            out.mkdir(parents=True, exist_ok=True)
        res = fly_to_sensor(
            link, sensor_lat=lat, sensor_lon=lon, radius_m=args.radius, loiter_alt_m=args.alt,
            direction=args.direction, turns=args.turns, turn_radius_m=args.turn_radius, wind_ms=wind,
            progress=bar, record_tlog=(out / "track.tlog") if out else None, check=not args.no_check,
            until=args.until, capture_timeout_s=args.capture_timeout, latency_s=args.latency,
            calibration=args.calibration)
    written = []
    if out is not None:
        for name in ("plan.json", "mission.waypoints", "mission.plan"):
            written.append(files.write(res.plan, out / name))
        if res.report is not None:
            from ..check import write_report
            written.append(write_report(res.report, out / "report.json"))
    plan = res.plan
    up = res.upload
    print(f"plan: {plan.path.word} {plan.expected_length_m:.0f} m, {plan.direction} circle "
          f"R {plan.circle_radius_m:.1f} m (commanded {plan.commanded_radius_m:g} m), "
          f"{len(plan.mission.items)} items, expected {plan.expected_time_s:.0f} s")
    how = res.latency.source if res.latency.source == "given" else f"{res.latency.source}, {res.latency.calibration}"
    print(f"hand-over: moment {res.latency.total_s:.3f} s after the state ({how}), switched "
          f"{res.actual_latency_s:.3f} s after it; upload {up.upload_s:.2f} s + verify {up.verify_s:.2f} s "
          f"(verified), {res.replans} re-plan(s)")
    if res.start_error is not None:
        e = res.start_error
        print(f"start: {e.distance_m:.1f} m from the plan's start when the mission became active "
              f"({e.along_m:+.1f} m along, {e.cross_m:+.1f} m across)")
    if res.captured:
        print(f"loiter captured {res.capture_vehicle_s:.1f} s after the mission started")
    else:
        print("loiter NOT captured before the timeout")
    _print_tail(res, written)
    return 0 if res.captured and (res.report is None or res.report.passed) else 1
