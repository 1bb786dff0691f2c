"""``loiterpath plan``: plan the route to a loiter over a sensor and export it (format from suffix)."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from ..errors import InputError, OperationError
from ._args import comma_floats

EXAMPLE = """\
example:
  loiterpath plan --from -35.3550,149.1500,100 --heading 90 --airspeed 22 --bank-limit 65 \\
      --sensor -35.363262,149.175237 --radius 120 --alt 120 --home -35.363262,149.165237,584 \\
      -o mission.waypoints -o route.geojson -o plan.json

  Positions are LAT,LON[,ALT] in degrees (negative values are fine); altitudes are metres above
  home, --home takes its altitude AMSL. The output format comes from each -o suffix:
  .waypoints (QGC WPL 110), .plan (QGroundControl), .geojson, .kml, .json (the plan itself).
"""


def _floats(text: str, n: tuple[int, ...], what: str) -> tuple[float, ...]:
    try:
        vals = comma_floats(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if len(vals) not in n:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return vals


def _latlonalt(text: str) -> tuple[float, ...]:
    return _floats(text, (3,), "LAT,LON,ALT")


def _latlon(text: str) -> tuple[float, ...]:
    return _floats(text, (2,), "LAT,LON")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="plan the route to a loiter over a sensor and export mission files",
        description="Plan the shortest flyable (Dubins) route from the aircraft to a loiter over a "
                    "ground sensor and write it as mission/route files (format from each suffix).",
        epilog=EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    a = p.add_argument_group("aircraft")
    a.add_argument("--from", dest="start", metavar="LAT,LON,ALT", type=_latlonalt, required=True,
                   help="aircraft position (deg) and altitude (m above home)")
    a.add_argument("--heading", type=float, required=True, metavar="DEG",
                   help="aircraft compass heading (deg from north, clockwise)")
    a.add_argument("--turning", choices=("cw", "ccw"), default=None,
                   help="the aircraft is turning this way now (a hold): the path does not start by "
                        "reversing that bank (default: straight flight)")
    a.add_argument("--turn-radius", type=float, metavar="M", help="turn radius to plan with (m)")
    a.add_argument("--airspeed", type=float, metavar="MS", help="airspeed (m/s); with --bank-limit "
                   "it sets the turn radius, with --turn-radius only the times")
    a.add_argument("--bank-limit", type=float, metavar="DEG", help="bank limit (deg), with --airspeed")
    a.add_argument("--true-airspeed", type=float, metavar="MS",
                   help="true airspeed the aircraft is measured to fly (m/s; default: --airspeed x EAS2TAS "
                        "at the loiter altitude); sets the times and the bank-limited turn radius")
    a.add_argument("--wind-from", type=float, metavar="DEG", help="wind direction it blows FROM (compass deg)")
    a.add_argument("--wind-speed", type=float, metavar="MS", help="wind speed (m/s)")
    t = p.add_argument_group("target")
    t.add_argument("--sensor", type=_latlon, required=True, metavar="LAT,LON", help="sensor position (deg)")
    t.add_argument("--radius", type=float, required=True, metavar="M", help="loiter radius to fly (m)")
    t.add_argument("--alt", type=float, required=True, metavar="M", help="loiter altitude (m above home)")
    t.add_argument("--direction", choices=("cw", "ccw", "either"), default="either",
                   help="loiter direction seen from above (default: either, the shorter)")
    t.add_argument("--turns", type=float, default=1, metavar="N", help="turns before --after (default 1)")
    t.add_argument("--after", choices=("loiter", "rtl"), default="loiter",
                   help="after the turns: keep loitering (default) or return to launch")
    m = p.add_argument_group("mission")
    m.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot")
    m.add_argument("--encoding", choices=("arcs", "waypoints"), default=None,
                   help="how the path is encoded (default: arcs on ArduPilot, waypoints on PX4)")
    m.add_argument("--home", type=_latlonalt, metavar="LAT,LON,ALT_AMSL",
                   help="home position; its altitude AMSL sets the EAS2TAS radius scaling")
    m.add_argument("--loiter-model", metavar="FILE", help="loiter model JSON (from loiterpath calibrate)")
    m.add_argument("--l1-period", type=float, default=15.0, metavar="S",
                   help="the vehicle's NAVL1_PERIOD (s, default 15)")
    m.add_argument("-o", "--output", action="append", required=True, metavar="FILE",
                   help="output file; repeat for several (.waypoints .plan .geojson .kml .json)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import files
    from ..mission import make_plan
    from ..mission.loiter_model import LoiterModel
    from ..mission.turn_radius import wind_from

    # every output path is checked before anything is planned or written
    outputs = []
    for out in args.output:
        path = files.check_output_path(out)
        if path not in outputs:
            outputs.append(path)
    if args.turn_radius is not None and args.bank_limit is not None:
        raise InputError("give --turn-radius or --airspeed with --bank-limit, not both")
    if args.turn_radius is None and (args.airspeed is None or args.bank_limit is None):
        raise InputError("give --turn-radius, or --airspeed and --bank-limit")
    if (args.wind_from is None) != (args.wind_speed is None):
        raise InputError("give --wind-from and --wind-speed together")
    wind = (0.0, 0.0) if args.wind_from is None else wind_from(args.wind_from, args.wind_speed)
    model = LoiterModel.load(args.loiter_model) if args.loiter_model else None
    try:
        plan = make_plan(
            start_lat=args.start[0], start_lon=args.start[1], start_alt_m=args.start[2],
            heading_deg=args.heading, sensor_lat=args.sensor[0], sensor_lon=args.sensor[1],
            radius_m=args.radius, loiter_alt_m=args.alt, turn_radius_m=args.turn_radius,
            airspeed_ms=args.airspeed, bank_limit_deg=args.bank_limit, wind_ms=wind,
            true_airspeed_ms=args.true_airspeed, direction=args.direction, turns=args.turns, after=args.after, autopilot=args.autopilot,
            encoding=args.encoding, loiter_model=model, l1_period_s=args.l1_period, home=args.home,
            turning=args.turning,
        )
    except InputError as exc:
        raise InputError(_cli_names(str(exc))) from None
    written = []
    for path in outputs:
        try:
            files.write(plan, path)
        except OSError as exc:
            raise OperationError(f"writing {path} failed ({exc.strerror or exc}); "
                                 f"written before it: {', '.join(map(str, written)) or 'nothing'}") from None
        written.append(path)
    print(summary(plan, written))
    return 0


#: make_plan argument names -> the options a CLI user typed
_OPTION_OF = {
    "turn_radius_m": "--turn-radius", "radius_m": "--radius", "loiter_alt_m": "--alt",
    "start_alt_m": "--from", "start_lat": "--from", "start_lon": "--from", "heading_deg": "--heading",
    "sensor_lat": "--sensor", "sensor_lon": "--sensor", "airspeed_ms": "--airspeed",
    "bank_limit_deg": "--bank-limit", "true_airspeed_ms": "--true-airspeed", "wind_ms": "--wind-speed", "turns": "--turns",
    "l1_period_s": "--l1-period", "home": "--home", "encoding": "--encoding",
}
_NAME_RE = re.compile(r"\b(" + "|".join(sorted(_OPTION_OF, key=len, reverse=True)) + r")\b")


def _cli_names(message: str) -> str:
    """Rewrite library argument names in ``message`` as the CLI options."""
    out = _NAME_RE.sub(lambda m: _OPTION_OF[m.group(1)], message)
    return re.sub(r"(--[a-z-]+), \1\b", r"\1", out)


def summary(plan, written=()) -> str:
    """The lines ``loiterpath plan`` prints about ``plan``."""
    n_nav = len(plan.mission.nav_items)
    turns = f"{plan.turns:g} turn{'s' if plan.turns != 1 else ''}"
    lines = [
        f"path {plan.path.word or '(none)'}: {plan.expected_length_m:.0f} m, expected "
        f"{plan.expected_time_s:.0f} s at {plan.groundspeed_ms:.1f} m/s, turn radius {plan.turn_radius_m:.1f} m",
        f"loiter {plan.direction} ({'clockwise' if plan.direction == 'cw' else 'counter-clockwise'}): "
        f"{plan.circle_radius_m:.1f} m flown (commanded {plan.commanded_radius_m:g} m), {turns}, "
        f"then {'RTL' if plan.after == 'rtl' else 'keep loitering'}, at {plan.loiter_alt_m:g} m",
        f"mission: {len(plan.mission)} items ({n_nav} after home)" if plan.mission.has_home
        else f"mission: {len(plan.mission)} items",
    ]
    lines[-1] += f", {plan.autopilot}, {plan.encoding} encoding"
    lines += [f"note: {n}" for n in plan.notes]
    lines += [f"wrote {Path(w)}" for w in written]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    from . import main

    sys.exit(main(["plan", *sys.argv[1:]]))
