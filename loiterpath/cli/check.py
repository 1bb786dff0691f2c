"""``loiterpath check``: did the aircraft fly the plan? Exit 0 pass, 1 fail, 2 bad input."""

from __future__ import annotations

import argparse
import sys

from ..errors import InputError
from ..progress import TerminalProgress

EPILOG = """\
examples:
  loiterpath check --plan plan.json --track flight.tlog
  loiterpath check --plan plan.json --track 00000012.BIN -o report.json --plot report.png
  loiterpath check --plan plan.json --track track.csv --transit-rms 8 --capture-hold 10
  loiterpath check --plan tour.json --track flight.tlog --plot tour.png   (a tour: every loiter in order)

track formats (by suffix): .tlog (MAVLink telemetry, GLOBAL_POSITION_INT), .bin (ArduPilot DataFlash,
POS or GPS), .csv (header t_s,lat,lon,alt_m[,heading_deg,groundspeed_ms,alt_amsl_m]; alt above home).
Threshold defaults scale with the plan's turn radius and circle (see docs or loiterpath.check.verdict).
exit codes: 0 every criterion passed, 1 a criterion failed, 2 bad input.
"""

# option name -> Thresholds field, help
THRESHOLD_OPTIONS = (
    ("--transit-rms", "transit_rms_m", "M", "max transit cross-track RMS (m); default max(10, 0.2 rho)"),
    ("--transit-max", "transit_max_m", "M", "max transit cross-track error (m); default max(25, 0.5 rho)"),
    ("--capture-band", "capture_band_m", "M", "radius band for capture (m); default max(2, 0.08 R)"),
    ("--capture-heading", "capture_heading_deg", "DEG", "course tolerance to the tangent (deg); default 20"),
    ("--capture-hold", "capture_hold_s", "S", "time the capture must hold (s); default 5"),
    ("--capture-time", "capture_time_max_s", "S", "latest capture after start (s); default 2 T + pi rho / V"),
    ("--radius-error", "radius_error_max_m", "M", "max |mean flown radius - planned| (m); default max(2, 0.08 R)"),
    ("--radius-spread", "radius_spread_max_m", "M", "max flown-radius std (m); default max(3, 0.05 R)"),
    ("--min-turns", "min_turns", "N", "turns to fly after capture; default min(1, plan turns)"),
    ("--altitude-rms", "altitude_rms_max_m", "M", "max loiter altitude RMS error (m); default 10"),
    ("--max-gap", "max_gap_s", "S", "longest allowed gap between samples (s); default max(3, 2 rho / V)"),
)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "check", help="check a flown track against the plan (exit 0 pass, 1 fail, 2 bad input)",
        description="Measure a flown track against the plan's continuous path and loiter circle\n"
                    "(transit cross-track error, loiter capture time, direction, radius, turns, altitude,\n"
                    "data gaps), print a summary and judge each criterion.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--plan", required=True, metavar="PLAN.json",
                   help="the plan (from loiterpath plan), or a tour's .json (from loiterpath tour)")
    p.add_argument("--track", required=True, metavar="FILE", help="flight.tlog, flight.bin or track.csv")
    p.add_argument("-o", "--output", metavar="REPORT.json", help="write the report as JSON")
    p.add_argument("--plot", metavar="REPORT.png", help="draw the plan and the flown track (needs matplotlib)")
    p.add_argument("--start-time", type=float, metavar="S",
                   help="mission start on the track's clock (s); default: found from the plan's start point")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the one-line result")
    g = p.add_argument_group("thresholds (override the plan-scaled defaults)")
    for opt, dest, mv, hlp in THRESHOLD_OPTIONS:
        g.add_argument(opt, dest=f"th_{dest}", type=float, metavar=mv, help=hlp)
    p.set_defaults(func=run)


def load_plan(path: str):
    """Read a Plan JSON file (NaN params written as null included); :class:`InputError` naming the file."""
    from ..files import read_plan

    return read_plan(path)


def thresholds_from_args(args):
    from ..check.verdict import Thresholds

    return Thresholds(**{dest: getattr(args, f"th_{dest}") for _, dest, _, _ in THRESHOLD_OPTIONS
                         if getattr(args, f"th_{dest}", None) is not None})


def _run_tour(args) -> int:
    """A tour plan (loiterpath tour ... -o tour.json): each loiter in order, its direction and turns,
    the cross-track of every leg (the single-sensor thresholds do not apply)."""
    from ..check.tour import check_tour, plot_tour, write_tour_report
    from ..check.track import read_track
    from ..tour.export import read_tour

    given = [opt for opt, dest, _, _ in THRESHOLD_OPTIONS if getattr(args, f"th_{dest}", None) is not None]
    if given:
        raise InputError(f"{', '.join(given)}: single-sensor thresholds; a tour is checked against its own")
    tour = read_tour(args.plan)
    if args.plot:
        from ..check.plot import require_matplotlib
        require_matplotlib()
    track = read_track(args.track)
    report = check_tour(tour, track, start_time_s=args.start_time)
    if args.output:
        write_tour_report(report, args.output)
    if args.plot:
        plot_tour(tour, track, report, args.plot)
    return _print_result(args, report.passed, report.summary_text(), ())


def _print_result(args, passed: bool, summary: str, failed) -> int:
    if args.quiet:
        print(f"check {'PASSED' if passed else 'FAILED'}" + ("" if passed or not failed else f": {', '.join(failed)}"))
    else:
        print(summary)
        for what, path in (("report", args.output), ("plot", args.plot)):
            if path:
                print(f"  {what} written to {path}")
    sys.stdout.flush()
    return 0 if passed else 1


def run(args) -> int:
    from ..check.report import check_track
    from ..check.track import read_track
    from ..tour.export import is_tour_file

    if is_tour_file(args.plan):
        return _run_tour(args)
    plan = load_plan(args.plan)
    thresholds = thresholds_from_args(args)
    if args.plot:
        from ..check.plot import require_matplotlib

        require_matplotlib()  # fail early (exit 2) with how to install it
    track = read_track(args.track)
    progress = TerminalProgress(quiet=args.quiet)
    report = check_track(plan, track, thresholds, progress=progress, start_time_s=args.start_time)
    progress.close()
    if args.output:
        report.save(args.output)
    if args.plot:
        from ..check.plot import plot_report

        plot_report(plan, track, report, args.plot)
    return _print_result(args, report.passed, report.summary_text(), report.failed)
