"""``loiterpath tour``: plan a data-collection tour over sensors from a CSV and export it."""

from __future__ import annotations

import argparse
import sys
import math

from ..errors import InputError
from .plan import _cli_names, _latlon, _latlonalt

EXAMPLE = """\
example:
  loiterpath tour --from -35.3632,149.1652,120 --heading 250 --airspeed 22 --bank-limit 45 \\
      --sensors sensors.csv --home -35.363262,149.165237,584 -o tour.plan -o tour.png -o tour.json

  sensors.csv (header required, any column order; turns default 1, direction default either,
  alt_m default --alt):
      lat,lon,radius_m,turns,direction,alt_m
      -35.352,149.178,150,2,ccw,100
      -35.360,149.190,150,1,either,120

  Up to 12 sensors the order and directions are the proven optimum of the true tour length; above,
  OR-Tools on the cost matrix then local search on the true length. Up to 12, the order is then
  chosen again on the legs as the autopilot flies them (exact up to 6, a local search above; 1 s).
  --end return flies back to --return-to (default the start) and circles there. Outputs: .waypoints, .plan, .json (the tour),
  .geojson, .kml, .png.
"""


def _order_words(tour) -> str:
    if tour.proven:
        return ", proven optimum order"
    if tour.method == "exact" and (tour.extra.get("refined_gain_m") or 0.0) > 0.5:
        return ", the model's proven optimum order re-optimised on the flown legs"
    return ""


def register(subparsers) -> None:
    p = subparsers.add_parser("tour", help="plan a data-collection tour over many sensors",
                              description="Plan a tour that loiters over every sensor of a CSV (exact "
                                          "legs, best order and directions) and write mission files.",
                              epilog=EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--from", dest="start", metavar="LAT,LON,ALT", type=_latlonalt, required=True,
                   help="aircraft position (deg) and altitude (m above home)")
    p.add_argument("--heading", type=float, required=True, metavar="DEG", help="compass heading (deg)")
    p.add_argument("--sensors", required=True, metavar="CSV", help="the sensors (see the example)")
    p.add_argument("--turn-radius", type=float, metavar="M", help="turn radius (m)")
    p.add_argument("--airspeed", type=float, metavar="MS", help="airspeed (m/s), with --bank-limit")
    p.add_argument("--bank-limit", type=float, metavar="DEG", help="bank limit (deg), with --airspeed")
    p.add_argument("--alt", type=float, default=100.0, metavar="M", help="alt_m where the CSV has none (m)")
    p.add_argument("--end", choices=("hold", "return"), default="hold", help="after the last sensor")
    p.add_argument("--return-to", type=_latlon, metavar="LAT,LON", help="where --end return goes (default: start)")
    p.add_argument("--return-radius", type=float, default=150.0, metavar="M", help="circle flown there (m)")
    p.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot")
    p.add_argument("--encoding", choices=("arcs", "waypoints"), help="legs as arcs or waypoints")
    p.add_argument("--home", type=_latlonalt, metavar="LAT,LON,ALT", help="home (alt AMSL)")
    p.add_argument("--method", choices=("auto", "exact", "heuristic", "nearest"), default="auto")
    p.add_argument("-o", "--output", action="append", default=[], metavar="FILE", help="output (repeatable)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..mission.tour_plan import make_tour_plan
    from ..tour.export import write_tour
    from ..tour.sensors_csv import read_sensors
    from ..files import check_output_path
    from ..geo import check_lat_lon

    for out in args.output:
        check_output_path(out)
    if args.turn_radius is None and (args.airspeed is None or args.bank_limit is None):
        raise InputError("give --turn-radius, or --airspeed and --bank-limit")
    if not math.isfinite(args.alt):
        raise InputError(f"--alt must be finite, got {args.alt}")
    sensors = read_sensors(args.sensors, args.alt)
    if not args.quiet and sys.stderr.isatty() and len(sensors) > 12:
        from ..tour.planner import default_budget_s
        print(f"planning a tour of {len(sensors)} sensors (about {default_budget_s(len(sensors)) + 0.002 * len(sensors):.0f} s)...",
              file=sys.stderr, flush=True)
    ret = None
    if args.end == "return":
        if args.return_to:
            check_lat_lon(*args.return_to, "--return-to")
        if not (math.isfinite(args.return_radius) and args.return_radius > 0):
            raise InputError(f"--return-radius must be > 0 m, got {args.return_radius}")
        lat, lon = args.return_to if args.return_to else args.start[:2]
        ret = (lat, lon, args.return_radius)
    try:
        tour = make_tour_plan(start_lat=args.start[0], start_lon=args.start[1], start_alt_m=args.start[2],
                              heading_deg=args.heading, sensors=sensors, turn_radius_m=args.turn_radius,
                              airspeed_ms=args.airspeed, bank_limit_deg=args.bank_limit, end=args.end,
                              return_to=ret, autopilot=args.autopilot, encoding=args.encoding,
                              home=args.home, method=args.method)
    except InputError as exc:  # name the options, not the library's arguments
        raise InputError(_cli_names(str(exc))) from None
    written = write_tour(tour, args.output) if args.output else []
    if not args.quiet:
        print(f"tour of {len(tour.order)} sensors: {tour.length_m:,.0f} m, about {tour.time_s:.0f} s at "
              f"{tour.airspeed_ms:.1f} m/s, turn radius {tour.turn_radius_m:.1f} m ({tour.method}"
              f"{_order_words(tour)})")
        model = tour.extra.get("model_length_m")
        if model is not None and tour.length_m - model > 0.5:
            print(f"legs as the autopilot flies them: +{tour.length_m - model:,.0f} m over the model's "
                  f"{model:,.0f} m (loiters left late before short arcs, no bank reversals out of them)")
        gain = tour.extra.get("refined_gain_m") or 0.0
        if gain > 0.5:
            print(f"order re-optimised on those legs: {gain:,.0f} m shorter than the model's optimum order flown")
        print("order: " + " ".join(f"{i + 1}{'+' if d == 'ccw' else '-'}" for i, d in zip(tour.order, tour.directions))
              + "   (sensor number, + ccw, - cw)")
        print(f"mission: {len(tour.mission.items)} items, {tour.autopilot}, {tour.encoding} encoding")
        for n in tour.notes:
            print(f"note: {n}")
        for w in written:
            print(f"wrote {w}")
    return 0
