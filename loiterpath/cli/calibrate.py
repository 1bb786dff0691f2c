"""``loiterpath calibrate``: fit the loiter model (flown vs commanded radius) from flown loiters."""

from __future__ import annotations

import argparse

from ..errors import InputError
from ._args import lat_lon

EPILOG = """\
examples:
  loiterpath calibrate --track flight.tlog -o loiter-model.json
  loiterpath calibrate --track flight.bin --plan plan.json -o loiter-model.json
  loiterpath calibrate --track a.tlog --track b.tlog --commanded 80 120 --centre -35.3632,149.1652 -o m.json
  loiterpath calibrate --connect udpin:0.0.0.0:14550 --duration 900 --save-tlog cal.tlog -o loiter-model.json

Where the commanded radii come from, first found: --commanded; the loiter items (MISSION_ITEM_INT in a
.tlog, CMD in a .bin) recorded in the log(s); the plan's commanded radius. The centre: --centre, the
loiter items, or the plan's sensor. Fly at least one full steady turn at each radius (two or three
radii fit gain and offset; one radius fits the offset only). The output is the model file the
planner reads. Live (--connect): the vehicle flies its own mission (nothing is commanded); its
mission is downloaded for the loiter items and positions are recorded for --duration seconds.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "calibrate", help="fit the loiter model from a flight that loitered at known radii",
        description="Find the steady loiters in a flight log, compare the flown radius with the commanded\n"
                    "one at the flight's altitude and speed, fit the loiter model (gain, offset), write it.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--track", action="append", metavar="FILE",
                   help="flight.tlog, flight.bin or track.csv (repeat for several flights)")
    p.add_argument("--connect", metavar="URL", help="record live from a vehicle instead (e.g. udpin:0.0.0.0:14550)")
    p.add_argument("--duration", type=float, default=600.0, metavar="S",
                   help="live: seconds to record (default 600)")
    p.add_argument("--save-tlog", metavar="FILE.tlog", help="live: also save what was received")
    p.add_argument("--plan", metavar="PLAN.json", help="the plan that was flown (centre, commanded radius, circle)")
    p.add_argument("--commanded", type=float, nargs="+", metavar="M", help="commanded loiter radii (m) flown")
    p.add_argument("--centre", "--center", metavar="LAT,LON", help="loiter centre (degrees)")
    p.add_argument("--home-alt", type=float, metavar="M",
                   help="home altitude AMSL (m) when the log has no AMSL altitude (default: the plan's home, else 0)")
    p.add_argument("--no-eas2tas", action="store_true", help="model without ArduPlane's EAS2TAS^2 radius scaling")
    p.add_argument("-o", "--output", required=True, metavar="MODEL.json", help="write the loiter model here")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


def _record(args):
    from ..check.live import record_live
    from ..link import connect
    from ..progress import TerminalProgress

    if not (args.duration > 0):
        raise InputError(f"--duration must be > 0 s, got {args.duration:g}")
    try:
        link = connect(args.connect)
    except InputError as exc:  # a malformed connection string or a missing serial device
        raise InputError(f"--connect {exc}" if str(exc).startswith(args.connect.split(",")[0]) else str(exc)) from None
    progress = TerminalProgress(quiet=args.quiet)
    try:
        log = record_live(link, args.duration, tlog_path=args.save_tlog, progress=progress)
    finally:
        progress.close()
        link.close()
    return log


def run(args) -> int:
    from ..check.calibrate import LoiterTarget, calibrate, targets_from_log
    from ..check.track import read_log
    from .check import load_plan

    plan = load_plan(args.plan) if args.plan else None
    if not args.track and args.connect is None:
        raise InputError("give --track FILE (one or more) or --connect URL")
    logs = [read_log(p) for p in (args.track or [])]
    if args.connect is not None:
        logs.append(_record(args))
    log_targets = [t for log in logs for t in targets_from_log(log)]
    if args.commanded:
        if any(c <= 1.0 for c in args.commanded):
            raise InputError("--commanded radii must be > 1 m")
        if args.centre:
            lat, lon = lat_lon(args.centre, "--centre")
            src = "--centre"
        elif plan is not None:
            lat, lon, src = plan.origin_lat, plan.origin_lon, "the plan's sensor"
        elif len(log_targets) == 1:
            lat, lon, src = log_targets[0].centre_lat, log_targets[0].centre_lon, "the loiter items in the log"
        else:
            raise InputError("--commanded needs a centre: give --centre LAT,LON or --plan")
        targets = [LoiterTarget(lat, lon, tuple(args.commanded), src)]
    elif log_targets:
        targets = log_targets
        if args.centre:
            lat, lon = lat_lon(args.centre, "--centre")
            targets = [LoiterTarget(lat, lon, tuple(sorted({c for t in log_targets for c in t.commanded_m})), "--centre")]
    elif plan is not None:
        lat, lon = lat_lon(args.centre, "--centre") if args.centre else (plan.origin_lat, plan.origin_lon)
        targets = [LoiterTarget(lat, lon, (plan.commanded_radius_m,), "the plan")]
    else:
        raise InputError("no commanded radius: the log has no loiter items; give --plan or --commanded")
    cal = calibrate([log.track for log in logs], targets, plan=plan, home_alt_amsl_m=args.home_alt,
                    use_eas2tas=not args.no_eas2tas)
    cal.save(args.output)
    if not args.quiet:
        print(cal.summary_text())
        print(f"  model written to {args.output}")
    return 0
